"""The NLP seed (IPOPT): reaches the goal within limits, beats the Newton seed's margin,
keeps the yaw of uni-directional tools, is deterministic, and plugs into solve_ik."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from planner.errors import InvalidConfig, UnreachableWaypoint
from planner.ik import IKParams, solve_ik
from planner.ik.seed import seed_candidates
from planner.ik.seed_nlp import NLPSeedParams, nlp_seed_candidates
from planner.ik.tracking import OMNIDIRECTIONAL, UNIDIRECTIONAL, _Problem
from planner.path import SurfacePath
from planner.robot import load_robot

SPONGE = np.array([0.0, 0.0, 0.12, 1.0, 0.0, 0.0, 0.0])
GOAL = np.array([0.5, -0.3, 0.65])
#: A goal rotation with the working direction turned 30 deg about the (vertical) normal.
YAW = math.radians(30.0)
GOAL_ROT = np.array(
    [[math.cos(YAW), -math.sin(YAW), 0.0], [math.sin(YAW), math.cos(YAW), 0.0], [0, 0, 1.0]]
)


@pytest.fixture(scope="module")
def robot():
    return load_robot()


@pytest.fixture(scope="module", params=[OMNIDIRECTIONAL, UNIDIRECTIONAL])
def problem(request, robot):
    return _Problem(robot, SPONGE, IKParams(), request.param)


def _common(robot):
    return dict(
        rest=robot.rest,
        lower=robot.lower,
        upper=robot.upper,
        continuous=robot.continuous,
        rng_seed=0,
        branch_distance=0.1,
        manipulability_weight=0.5,
    )


def _nlp(problem, goal=GOAL, count=4):
    r = problem.robot
    return nlp_seed_candidates(
        problem.solver, problem.limits, goal, GOAL_ROT, True, count=count, **_common(r)
    )


def test_seeds_reach_the_goal_within_limits_best_first(problem):
    seeds, failed = _nlp(problem)
    r, p = problem.robot, problem.params
    assert seeds and len(seeds) + len(failed) <= 6
    assert [s.score for s in seeds] == sorted((s.score for s in seeds), reverse=True)
    for s in seeds:
        pos, rot = r.fk(s.theta, SPONGE)
        d = pos - GOAL
        assert abs(d @ GOAL_ROT[:, 2]) <= p.contact_tolerance
        assert np.linalg.norm(d @ GOAL_ROT[:, :2]) <= p.path_tolerance
        assert rot[:, 2] @ GOAL_ROT[:, 2] >= math.cos(p.tilt_tolerance)
        assert np.all(r.within_limits(s.theta, r.position_margin - 1e-9))
        assert np.all(np.abs(s.theta[r.continuous]) <= math.pi)
        assert 0.0 <= s.margin <= 1.0
        yaw = math.atan2(GOAL_ROT[:, 1] @ rot[:, 0], GOAL_ROT[:, 0] @ rot[:, 0])
        if "working_direction" in {t.name for t in problem.solver.tasks}:
            assert abs(yaw) <= p.yaw_tolerance
    again, _ = _nlp(problem)
    assert [s.theta.tobytes() for s in again] == [s.theta.tobytes() for s in seeds]


def test_omni_yaw_is_free_uni_yaw_is_held(robot):
    """The best omni seed turns the tool away from the goal's x; the uni seed cannot."""
    yaws = {}
    for cls in (OMNIDIRECTIONAL, UNIDIRECTIONAL):
        seeds, _ = _nlp(_Problem(robot, SPONGE, IKParams(), cls))
        _, rot = robot.fk(seeds[0].theta, SPONGE)
        yaws[cls] = abs(math.atan2(GOAL_ROT[:, 1] @ rot[:, 0], GOAL_ROT[:, 0] @ rot[:, 0]))
    assert yaws[UNIDIRECTIONAL] <= IKParams().yaw_tolerance
    assert yaws[OMNIDIRECTIONAL] > 2.0 * IKParams().yaw_tolerance  # measured: 0.17 rad


def test_nlp_margin_beats_the_newton_seed(problem):
    """Measured: 0.346 vs 0.317 (omni) and 0.346 vs 0.333 (uni) at this goal, inside the
    PR2's soft limits (0.44 vs 0.37 and 0.44 vs 0.05 to its <limit> values)."""
    r = problem.robot
    newton, _ = seed_candidates(
        problem.solver,
        problem.limits,
        GOAL,
        GOAL_ROT,
        True,
        count=24,
        iterations=60,
        step_size=0.4,
        **_common(r),
    )
    nlp, _ = _nlp(problem)
    assert max(s.margin for s in nlp) >= max(s.margin for s in newton) + 0.01
    best_newton = max(newton, key=lambda s: s.margin)
    assert nlp[0].manipulability >= 0.95 * best_newton.manipulability


def test_unreachable_goal_gives_no_seed(problem):
    seeds, failed = _nlp(problem, goal=np.array([2.0, 0.0, 0.6]), count=1)
    assert seeds == [] and len(failed) == 3
    for theta, step in failed:
        assert np.all(problem.robot.within_limits(theta, problem.robot.position_margin - 1e-9))
        assert np.linalg.norm(step.position - np.array([2.0, 0.0, 0.6])) > 0.5


def test_solve_ik_with_the_nlp_seed_tracks_a_stroke(robot):
    n = 60
    a, b = np.array([0.45, -0.35, 0.65]), np.array([0.6, -0.25, 0.65])
    path = SurfacePath(
        np.linspace(a, b, n),
        np.tile([0.0, 0.0, 0.0, 1.0], (n, 1)),
        np.ones(n, bool),
        np.zeros(n, int),
        tool_class=UNIDIRECTIONAL,
    )
    params = IKParams(seed_method="nlp")
    res = solve_ik(path, robot, SPONGE, params)
    newton = solve_ik(path, robot, SPONGE)
    assert len(res.path) == n and res.errors.summary()["max_in_plane_contact"] <= 1e-3
    assert res.seed_margin > newton.seed_margin
    far = dataclasses.replace(path, position=path.position + [1.5, 0.0, 0.0])
    with pytest.raises(UnreachableWaypoint) as exc:
        solve_ik(far, robot, SPONGE, params)
    assert exc.value.index == 0


def test_parameters_are_validated():
    with pytest.raises(InvalidConfig, match="seed_method"):
        IKParams(seed_method="bfgs")
    with pytest.raises(InvalidConfig):
        IKParams(nlp_seed_starts=-1)
    with pytest.raises(InvalidConfig):
        NLPSeedParams(band_fraction=0.0)
    with pytest.raises(InvalidConfig):
        NLPSeedParams(hessian="newton")
