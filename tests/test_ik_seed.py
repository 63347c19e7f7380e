"""The seed: deterministic multi-start IK that ranks branches by margin and manipulability."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from scipy.spatial.transform import Rotation

from extraction import Surface
from planner.errors import InvalidConfig
from planner.ik import IKParams, solve_ik
from planner.ik.seed import SEED_ROTATION_STEP, aim_rotation, seed_candidates, starts
from planner.ik.tracking import OMNIDIRECTIONAL, _Problem
from planner.path import SurfacePath
from planner.robot import load_robot

SPONGE = np.array([0.0, 0.0, 0.12, 1.0, 0.0, 0.0, 0.0])
GOAL = np.array([0.5, -0.3, 0.65])


@pytest.fixture(scope="module")
def problem():
    return _Problem(load_robot(), SPONGE, IKParams(), OMNIDIRECTIONAL)


def seed_options(problem, count: int, iterations: int, rng_seed: int = 0) -> dict:
    """The keyword arguments of ``seed_candidates`` for the problem's robot."""
    r = problem.robot
    return dict(
        rest=r.rest,
        lower=r.lower,
        upper=r.upper,
        continuous=r.continuous,
        count=count,
        iterations=iterations,
        step_size=0.4,
        rng_seed=rng_seed,
        branch_distance=0.1,
        manipulability_weight=0.5,
    )


def _seeds(problem, rng_seed=0, count=12):
    return seed_candidates(
        problem.solver,
        problem.limits,
        GOAL,
        np.eye(3),
        True,
        **seed_options(problem, count, 60, rng_seed),
    )


def test_starts_are_deterministic_and_in_limits(problem):
    r = problem.robot
    a = starts(r.lower, r.upper, r.continuous, r.rest, 8, 0)
    b = starts(r.lower, r.upper, r.continuous, r.rest, 8, 0)
    assert a.tobytes() == b.tobytes() and a.shape == (10, 7)
    np.testing.assert_array_equal(a[0], r.rest)
    lim = ~r.continuous
    assert np.all((a[:, lim] >= r.lower[lim]) & (a[:, lim] <= r.upper[lim]))
    assert not np.array_equal(a, starts(r.lower, r.upper, r.continuous, r.rest, 8, 1))


def test_seeds_reach_the_goal_best_branch_first(problem):
    seeds, _ = _seeds(problem)
    assert len(seeds) >= 2  # the arm has several branches for a tool-down pose
    scores = [s.score for s in seeds]
    assert scores == sorted(scores, reverse=True)
    r = problem.robot
    for s in seeds:
        p, rot = r.fk(s.theta, SPONGE)
        assert np.linalg.norm(p - GOAL) <= 1e-3
        assert rot[2, 2] >= np.cos(np.radians(1.0))
        assert 0.0 <= s.margin <= 1.0
        assert np.all(r.within_limits(s.theta, r.position_margin - 1e-9))
    # Distinct branches.
    for i in range(len(seeds)):
        for j in range(i):
            assert np.abs(seeds[i].theta - seeds[j].theta).max() > 0.1
    again, _ = _seeds(problem)
    assert [s.theta.tobytes() for s in again] == [s.theta.tobytes() for s in seeds]


def test_unreachable_goal_gives_no_seed(problem):
    seeds, failed = seed_candidates(
        problem.solver,
        problem.limits,
        np.array([2.0, 0, 0.6]),
        np.eye(3),
        True,
        **seed_options(problem, 2, 30),
    )
    assert seeds == [] and len(failed) == 4


#: A goal reachable only with r_upper_arm_roll_joint at its lower margin (-3.73 rad) and
#: r_shoulder_lift_joint at its lower one: a 0.45 m high table beside the right shoulder
#: (found by a random search of tool-down goals; the former 0.91 m high one, with the
#: upper arm roll at 0.78 rad, is past its 0.65 rad soft limit).
MARGIN_SURFACE = Surface((0.3, 0.3), (-0.35, -0.85, 0.45))
MARGIN_GOAL = np.array([-0.2, -0.68, 0.45])


def test_goal_at_a_limit_margin_is_seeded_without_the_posture_pull(problem):
    rotation = np.asarray(MARGIN_SURFACE.rotation)
    common = seed_options(problem, 16, 60)
    goal = (problem.limits, MARGIN_GOAL, rotation, True)
    with_posture, _ = seed_candidates(problem.solver, *goal, **common)
    without, _ = seed_candidates(problem.without_posture(), *goal, **common)
    assert not with_posture and without
    # solve_ik falls back to the posture-free search and meets every tolerance
    quat = Rotation.from_matrix(rotation).as_quat()
    path = SurfacePath(
        MARGIN_GOAL[None],
        quat[None],
        np.array([True]),
        np.array([0]),
        MARGIN_SURFACE,
        OMNIDIRECTIONAL,
    )
    params = IKParams()
    res = solve_ik(path, problem.robot, SPONGE, params)
    assert res.errors.contact_distance[0] <= params.contact_tolerance
    assert res.errors.tilt[0] <= params.tilt_tolerance
    upper_arm_roll = problem.robot.joint_names.index("r_upper_arm_roll_joint")
    margin = res.path.angles[0, upper_arm_roll] - problem.robot.lower[upper_arm_roll]
    assert problem.robot.position_margin - 1e-9 <= margin < 0.05  # inside, near the limit


def test_seed_steps_aim_at_most_one_step_along_the_rotation():
    """Far from the goal a seed step aims SEED_ROTATION_STEP along the way, never at an
    antipode where the sine rows vanish."""
    goal = np.eye(3)
    near = pin.exp3(np.array([0.0, 0.5, 0.0]))
    assert aim_rotation(near, goal, False) is goal
    assert aim_rotation(near, goal, True) is goal
    flipped = pin.exp3(np.array([3.0, 0.0, 0.0]))  # the tool ~172 deg off
    aim = aim_rotation(flipped, goal, False)
    assert np.linalg.norm(pin.log3(flipped.T @ aim)) == pytest.approx(SEED_ROTATION_STEP)
    assert np.linalg.norm(pin.log3(aim.T @ goal)) == pytest.approx(3.0 - SEED_ROTATION_STEP)
    free = aim_rotation(flipped, goal, True)  # yaw free: only z turns, towards the goal's
    z_angle = math.acos(np.clip(free[:, 2] @ flipped[:, 2], -1.0, 1.0))
    assert z_angle == pytest.approx(SEED_ROTATION_STEP)
    assert free[:, 2] @ goal[:, 2] > flipped[:, 2] @ goal[:, 2]
    opposite = np.diag([1.0, -1.0, -1.0])  # exactly upside down
    assert abs(aim_rotation(opposite, goal, True)[:, 2] @ goal[:, 2]) < 0.99


def test_the_seed_of_the_starts_is_a_non_negative_integer_at_its_edges():
    for ok in (0, 2**63 - 1):
        assert IKParams(seed_rng_seed=ok).seed_rng_seed == ok
    for bad in (-1, 2**63, 1.5, True):
        with pytest.raises(InvalidConfig, match=r"seed_rng_seed.*\[0, 2\*\*63\)"):
            IKParams(seed_rng_seed=bad)
