"""planner.timing.reachability runs TOPP-RA's passes as toppra does, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest
import toppra
import toppra.algorithm
import toppra.constraint

from planner.timing.geometry import box_constraints
from planner.timing.reachability import time_optimal

Code = toppra.algorithm.ParameterizationReturnCode


def _algo(seed: int, n_grid: int = 300, vlim=None, alim=None, cap=None):
    """A TOPP-RA problem on a random smooth 3-joint path, as the strokes build theirs."""
    rng = np.random.default_rng(seed)
    knots = np.linspace(0.0, 1.0, 12)
    q = np.cumsum(rng.normal(0.0, 0.2, (12, 3)), axis=0)
    path = toppra.SplineInterpolator(knots, q)
    grid = np.linspace(0.0, 1.0, n_grid)
    vlim = np.full(3, 1.5) if vlim is None else vlim
    alim = np.full(3, 4.0) if alim is None else alim
    velocity, acceleration = box_constraints(vlim, alim)
    if cap is not None:
        upper = np.column_stack([np.broadcast_to(vlim, (len(grid), 3)), cap(grid)])
        table = dict(zip(grid.tolist(), np.stack([-upper, upper], axis=2), strict=True))
        velocity = toppra.constraint.JointVelocityConstraintVarying(table.__getitem__)
        path = toppra.SplineInterpolator(knots, np.column_stack([q, knots]))
        alim = np.append(alim, 1e3)
        acceleration = box_constraints(np.append(vlim, 1.0), alim)[1]
    return toppra.algorithm.TOPPRA(
        [velocity, acceleration], path, gridpoints=grid, solver_wrapper="seidel"
    )


def _same(a, b) -> None:
    assert a.return_code == b.return_code
    for name in ("K", "sd_vec", "sdd_vec"):
        x, y = getattr(a, name, None), getattr(b, name, None)
        if x is None or y is None:
            assert x is None and y is None, name
        else:
            np.testing.assert_array_equal(np.asarray(x), np.asarray(y), err_msg=name)


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("speeds", [(0.0, 0.0), (0.05, 0.0), (0.0, 0.05)])
def test_the_profile_is_toppras_bit_for_bit(seed, speeds):
    reference = _algo(seed)
    reference.compute_parameterization(*speeds)
    ours = time_optimal(_algo(seed), *speeds)
    assert ours.return_code == Code.Ok
    _same(ours, reference.problem_data)


def test_a_varying_cap_on_an_identity_dimension_too():
    def cap(s):
        return 0.3 + 0.25 * np.sin(9.0 * s) ** 2

    reference = _algo(7, cap=cap)
    reference.compute_parameterization(0.0, 0.0)
    ours = time_optimal(_algo(7, cap=cap), 0.0, 0.0)
    _same(ours, reference.problem_data)
    # and the cap is in force: the path speed stays under it
    assert np.all(ours.sd_vec <= cap(ours.gridpoints) * (1 + 1e-6))


def test_a_start_speed_out_of_the_controllable_set_fails_as_toppras():
    reference = _algo(1)
    reference.compute_parameterization(50.0, 0.0)
    ours = time_optimal(_algo(1), 50.0, 0.0)
    assert ours.return_code == Code.FailUncontrollable
    assert ours.sd_vec is None
    _same(ours, reference.problem_data)


def test_negative_speeds_are_refused():
    with pytest.raises(ValueError, match="path speeds must be >= 0"):
        time_optimal(_algo(0), -0.1, 0.0)


def test_an_end_speed_no_stage_can_reach_fails_as_toppras():
    # 0.2 /s at the end of seed 1's path leaves a stage with no controllable speed: the
    # backward pass stops at a NaN (toppra warns), and nothing of a profile is kept
    reference = _algo(1)
    reference.compute_parameterization(0.0, 0.2)
    ours = time_optimal(_algo(1), 0.0, 0.2)
    assert ours.return_code == Code.FailUncontrollable
    assert ours.sd_vec is None and ours.K is None
    _same(ours, reference.problem_data)
