"""The timing's path helpers: one-pass spline derivatives, shared toppra constraints."""

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

from planner.timing import corners
from planner.timing.corners import distinct_waypoints
from planner.timing.geometry import box_constraints, derivatives


def test_derivatives_match_scipy_inside_at_knots_and_beyond():
    rng = np.random.default_rng(3)
    x = np.concatenate([[0.0], np.cumsum(rng.uniform(0.01, 0.2, 30))])
    spline = CubicSpline(x, rng.normal(size=(31, 8)))
    s = np.concatenate([np.linspace(-0.05, x[-1] + 0.05, 2000), x])
    for k, value in enumerate(derivatives(spline, s)):
        np.testing.assert_allclose(value, spline(s, k), rtol=1e-12, atol=1e-12)
    # without the position: None, and the same derivatives bit for bit
    p0, *rest = derivatives(spline, s, position=False)
    assert p0 is None
    for a, b in zip(rest, derivatives(spline, s)[1:], strict=True):
        assert np.array_equal(a, b)


def test_box_constraints_are_shared_per_limits_and_validated():
    v, a = np.array([1.0, 2.0]), np.array([3.0, 4.0])
    first = box_constraints(v, a)
    assert box_constraints(v.copy(), a.copy()) == first  # the same objects
    assert box_constraints(v, a * 2)[1] is not first[1]
    np.testing.assert_array_equal(first[1].alim, [[-3.0, 3.0], [-4.0, 4.0]])
    with pytest.raises(ValueError):
        box_constraints(np.array([0.0, 1.0]), a)  # toppra: lower limit >= upper limit


#: The definition of distinct_waypoints: compare each waypoint with the last kept.
_walk = corners._distinct_walk


@pytest.mark.parametrize("tol", [1e-9, 1e-3])
def test_distinct_waypoints_equal_the_walk_with_repeats_and_small_steps(tol):
    rng = np.random.default_rng(11)
    for trial in range(40):
        n = int(rng.integers(1, 30))
        q = np.cumsum(rng.normal(scale=0.01, size=(n, 3)), axis=0)
        if trial % 2:  # exact repeats (the dense IK path repeats every other waypoint)
            q = np.repeat(q, rng.integers(1, 4, n), axis=0)
        if trial % 5 == 0:  # steps inside the tolerance: the walk decides
            q[rng.random(q.shape[0]) < 0.3] *= 1.0 + 1e-10
        if trial % 7 == 0:  # the path ends in repeats, or is one point repeated
            q = np.vstack([q, q[-1:], q[-1:]]) if trial % 2 else np.repeat(q[:1], 4, axis=0)
        got = distinct_waypoints(q, tol)
        np.testing.assert_array_equal(got, _walk(q, tol))
        assert got.dtype.kind == "i"
