"""The step solver's in-buffer boxes and its unconstrained-step check, against the
constraints' own boxes and the residual tolerance at its edge."""

from __future__ import annotations

import numpy as np
import pytest

from planner.ik import IKParams
from planner.ik.step import _within
from planner.ik.tracking import _Problem
from planner.robot import load_robot

SPONGE = np.array([0.0, 0.0, 0.12, 1.0, 0.0, 0.0, 0.0])
TOL = IKParams().qp_residual_tolerance


def _check(values, lower, upper, tol=TOL) -> bool:
    values, lower, upper = (np.asarray(v, dtype=float) for v in (values, lower, upper))
    both = np.empty((2, values.size))
    return _within(values, lower, upper, both[0], both[1], both, tol)


def test_within_accepts_rows_up_to_the_tolerance_outside_their_bounds():
    lo, hi = np.array([-1.0, 0.0, -np.inf]), np.array([1.0, 0.0, np.inf])
    assert _check([0.0, 0.0, 5.0], lo, hi)
    assert _check([-1.0 - TOL, TOL, -1e300], lo, hi)  # at the edge: accepted
    assert not _check([-1.0 - 1.01 * TOL, 0.0, 0.0], lo, hi)
    assert not _check([0.0, 1.01 * TOL, 0.0], lo, hi)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_within_refuses_a_step_that_is_not_a_number(bad):
    # NaN compares false with every bound, and an infinite value against an infinite
    # bound is NaN: neither may pass for a step within its rows
    with np.errstate(invalid="ignore"):  # inf - inf
        assert not _check([0.0, bad, 0.0], [-1.0, -np.inf, -1.0], [1.0, np.inf, 1.0])


def test_the_tracking_boxes_made_in_place_are_the_constraints_own():
    robot = load_robot("pr2")
    prob = _Problem(robot, SPONGE, IKParams(), "omnidirectional")
    solver, limits, velocity = prob.solver, prob.limits, prob.velocity
    rng = np.random.default_rng(5)
    for i in range(8):
        theta = robot.rest + rng.normal(0.0, 0.3, robot.nv)
        prev = None if i == 0 else theta - rng.normal(0.0, 0.02, robot.nv)
        step = solver.state(theta, robot.to_config(theta), prev, 0.02, np.zeros(3), np.eye(3), True)
        for boxes in ((limits, velocity), [limits, velocity]):  # the tuple, and not it
            *_, box_lo, box_hi = solver._assemble(step, boxes, None, inequalities=None)
            lo, hi = limits.box(step)
            v_lo, v_hi = velocity.box(step)
            np.testing.assert_array_equal(box_lo, np.maximum(lo, v_lo))
            np.testing.assert_array_equal(box_hi, np.minimum(hi, v_hi))
        # the joint limits alone (the seed search's boxes) take the general path
        *_, box_lo, box_hi = solver._assemble(step, (limits,), None, inequalities=None)
        np.testing.assert_array_equal(box_lo, limits.box(step)[0])
        np.testing.assert_array_equal(box_hi, limits.box(step)[1])
