"""Transitions that raising cannot clear: detours, the rest pose's floors, and UR5 walls.

The synthetic cases use a joint-space obstacle (a bump of negative tool height around the
midpoint of a leg) so that the judge, the candidates and the timing's detour hook are
exercised in milliseconds; the robot cases are walls of the randomized planning suite
(tests/test_plan_robots.py) on which the UR5 and the PR2 used to fail.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from extraction import Surface, extract_pattern, load_demonstration, load_surface
from planner.check import check_plan
from planner.detour import DETOUR_STEP, Detour, LegJudge, detour_leg, leg_samples
from planner.errors import TimingInfeasible
from planner.ik import IKParams
from planner.pipeline import PlanOptions, collision_scene, plan_pattern, write_plan
from planner.robot import load_robot
from planner.timing import Limits, StrokeInput, TimingParams, TransitionInput, time_plan
from planner.transition_scene import TransitionScene

N = 3
NAMES = ("j0", "j1", "j2")
LIMITS = Limits(NAMES, np.full(N, 2.0), np.full(N, 3.0), np.full(N, 30.0))
A = np.array([-0.6, 0.0, 0.0])
B = np.array([0.6, 0.0, 0.3])
#: The obstacle: tool height < 0 within 0.2 rad of this configuration.
OBSTACLE = np.array([0.0, 0.0, 0.15])


def bump_heights(angles: np.ndarray) -> np.ndarray:
    """Tool height [m]: 0.05 m everywhere, below the surface near OBSTACLE."""
    d = np.linalg.norm(np.atleast_2d(angles) - OBSTACLE, axis=1)
    return 0.05 - 0.1 * np.exp(-((d / 0.2) ** 2))


def judge() -> LegJudge:
    return LegJudge(bump_heights, None, floor=0.01, slack=2.5e-4)


def test_legs_are_sampled_by_joint_travel():
    line = leg_samples(A, B)
    assert line.shape[0] == math.ceil(1.2 / DETOUR_STEP) + 1
    assert np.max(np.abs(np.diff(line, axis=0))) <= DETOUR_STEP + 1e-12
    assert leg_samples(A, A + 1e-3).shape[0] == 32  # short lifts keep the 32 samples


def test_a_leg_through_the_obstacle_gets_a_detour_that_clears_it():
    j = judge()
    assert j.margin(A, B) < 0.0
    rest = np.array([0.0, 1.0, 0.0])
    via = detour_leg(j, A, B, rest)
    assert via is not None and via.shape == (1, N)  # one via point suffices here
    assert j.chain(np.vstack([A, via, B])) >= 0.0
    np.testing.assert_array_equal(via, detour_leg(j, A, B, rest))  # deterministic


def test_joint_bounds_rule_out_via_points():
    j = LegJudge(bump_heights, None, 0.01, 2.5e-4, lower=np.full(N, -0.7), upper=np.full(N, 0.7))
    assert j.margin(A, np.array([0.0, 0.8, 0.0])) == -math.inf
    # the rest pose is out of bounds and every other candidate crosses the bump:
    # no detour, the leg is left to the timing's refusal
    wall = LegJudge(
        lambda q: np.where(np.abs(np.atleast_2d(q)[:, 0]) < 0.1, -1.0, 1.0),
        None,
        0.01,
        2.5e-4,
        lower=np.full(N, -0.7),
        upper=np.full(N, 0.7),
    )
    assert detour_leg(wall, A, B, np.array([0.0, 2.0, 0.0])) is None


def _stroke(at: np.ndarray) -> StrokeInput:
    rows = np.vstack([at, at + np.array([0.0, 0.0, 0.01])])
    return StrokeInput(rows, np.array([0.0, 0.01]), np.array([True, True]))


def test_the_timing_detours_a_refused_transition_and_proves_it():
    rest = np.array([0.0, 1.0, 0.0])
    strokes = [_stroke(A), _stroke(B)]
    empty = np.zeros((0, N))
    transitions = [TransitionInput(empty) for _ in range(3)]
    params = TimingParams()

    def heights(q):  # only the leg between the strokes meets the obstacle
        return bump_heights(q)

    with pytest.raises(TimingInfeasible, match="segment 2 .* dips"):
        time_plan(strokes, transitions, rest, LIMITS, 0.2, params, min_height=heights)
    hook = Detour(judge(), rest, params.duplicate_tol)
    timed = time_plan(
        strokes, transitions, rest, LIMITS, 0.2, params, min_height=heights, detour=hook
    )
    between = timed.report["transitions"][1]
    assert between["legs"] == 2  # one detour via point
    h = bump_heights(timed.trajectory.positions)
    assert float(np.min(h)) >= -params.height_tolerance
    # a hook with nothing to offer leaves the first refusal standing
    with pytest.raises(TimingInfeasible, match="segment 2 .* dips"):
        time_plan(
            strokes,
            transitions,
            rest,
            LIMITS,
            0.2,
            params,
            min_height=heights,
            detour=lambda *_: None,
        )


#: Walls of tests/test_plan_robots.py (cases 206 and 168, SUITE_SEED 909). The PR2 wall is
#: case 168 grown from 0.205 x 0.276 m to 0.23 x 0.31 m (same corner, yaw and normal): the
#: forearm of the rest pose [-0.8, -0.33, -1.0, -1.0, 0, -1.5, 0] (inside the URDF's soft
#: limits) is 11 mm inside its table's far corner, which it clears by 32 mm at the case's size.
UR5_WALL_AT_REST = Surface(
    (0.28568380190870746, 0.28823735113590354),
    (0.4465826522484816, 0.2276011981657928, 0.15349491156108436),
    -0.8513744751588406,
    (-0.7521868256413594, -0.6589499065418973, 0.0),
)
PR2_WALL_THROUGH_REST = Surface(
    (0.23, 0.31),
    (0.7340537800883189, -0.3119643479466394, 0.857777094166103),
    3.702006601202814,
    (-0.5315368716316167, 0.8470351551713036, 0.0),
)


def test_a_table_pair_inside_its_margin_at_rest_keeps_its_rest_distance():
    robot = load_robot("ur5")
    scene = collision_scene(robot, UR5_WALL_AT_REST, IKParams())
    at_rest, pair = scene.clearance(robot.to_config(robot.rest))
    assert at_rest < -scene.tolerance  # the wall is inside the 2 cm margin of the wrist
    hook = TransitionScene(scene, robot.rest)
    assert hook.rest_error() is None
    slack, _ = hook.angle_clearances(robot.rest[None, :])
    assert slack[0] >= -1e-12
    assert hook.floor[pair] == pytest.approx(at_rest + scene.required[pair])
    other = np.flatnonzero(hook.floor != scene.required)
    assert list(other) == [pair]  # every other pair keeps its margin


def test_a_rest_pose_inside_the_table_is_the_typed_error():
    robot = load_robot("pr2")
    hook = TransitionScene(collision_scene(robot, PR2_WALL_THROUGH_REST, IKParams()), robot.rest)
    err = hook.rest_error()
    assert err is not None and err.where == "the rest pose" and err.distance < 0.0
    assert "r_forearm_link" in err.links and "table" in err.links


#: A UR5 wall (case 98 of tests/test_plan_robots.py) whose transition between strokes
#: crossed IK branches and swung the duster 11-22 mm through the wall.
UR5_WALL_BRANCHES = Surface(
    (0.21121815098343283, 0.20050319013431933),
    (0.5608467610292466, 0.2250432516654995, 0.13791041187685685),
    -0.9707042247200142,
    (-0.8252836066658101, -0.5647184861226632, 0.0),
)


@pytest.mark.parametrize(("surface", "tool"), [(UR5_WALL_BRANCHES, "duster")])
def test_a_ur5_wall_that_used_to_fail_plans_and_passes_the_check(surface, tool, tmp_path):
    from importlib.resources import files

    samples = files("extraction.samples")
    training = load_surface(str(samples / "training.yaml"))
    pattern = extract_pattern(load_demonstration(str(samples / f"{tool}.csv")), training).pattern
    plan = plan_pattern(pattern, surface, PlanOptions(tool=tool, robot="ur5"))
    file = tmp_path / "plan.json"
    write_plan(plan, file)
    report = check_plan(file)
    assert report.passed, report.failed


#: Case 17 of tests/test_plan_robots.py: a UR5 wall whose approach from rest to the first
#: lift point swings wrist 1 by 3.7 rad and the sweeper 12 cm through the wall.
UR5_WALL_APPROACH = Surface(
    (0.26411614025336727, 0.2091988851023225),
    (0.5577159295323756, 0.25796238059649373, 0.05736309218935283),
    -1.488390317699312,
    (-0.9966065458263452, -0.08231277431894056, 0.0),
)
#: Its first lift configuration (rounded to 1 mrad) [rad].
UR5_FIRST_LIFT = np.array([0.114, -0.532, 2.596, -5.223, -1.614, -1.572])


def test_a_leg_no_single_via_point_clears_gets_two():
    from planner.detour import _candidates, _pushed
    from planner.pipeline import CLEARANCE_FLOOR, CLEARANCE_SLACK, _clearance
    from planner.tools import get_tool

    robot = load_robot("ur5")
    hook = TransitionScene(collision_scene(robot, UR5_WALL_APPROACH, IKParams()), robot.rest)
    heights = _clearance(robot, get_tool("sweeper"), UR5_WALL_APPROACH)
    m = robot.position_margin
    j = LegJudge(heights, hook, CLEARANCE_FLOOR, CLEARANCE_SLACK, robot.lower + m, robot.upper - m)
    a, b = robot.rest, UR5_FIRST_LIFT
    assert j.margin(a, b) < -0.1
    singles = [*_candidates(a, b, robot.rest), *_pushed(j, a, b)]
    assert all(j.chain(np.vstack([a, c, b])) < 0.0 for c in singles)
    via = detour_leg(j, a, b, robot.rest)
    assert via is not None and via.shape == (2, 6)
    assert j.chain(np.vstack([a, via, b])) >= 0.0
