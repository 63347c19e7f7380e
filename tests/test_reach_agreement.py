"""Reach map vs the planner's IK and a 32-start IK (issue 4): every reachable point is
reached by ``solve_ik``; false "unreachable" verdicts <= 1 %. The default run measures a
few small surfaces at a coarse grid; the issue's 20 random surfaces run with
CLEANPLAN_SLOW=1."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest

from extraction import Surface
from planner.ik import IKParams
from planner.reach import PointParams, ReachParams
from planner.reach.agreement import REFERENCE_SEEDS, measure_agreement, planner_agrees
from planner.reach.footprint import base_clear_of_table
from planner.reach.surfaces import SurfaceSampler, random_surfaces
from planner.robot import load_robot
from planner.tools import get_tool

#: The PR2 base footprint [m] (robots/pr2.yaml).
PR2_FOOTPRINT = load_robot(None).footprint

SLOW = bool(os.environ.get("CLEANPLAN_SLOW"))
#: The issue's bound on the false-unreachable rate (over the unreachable verdicts).
FALSE_UNREACHABLE_MAX = 0.01
#: Bound on the map-reachable points the planner's IK fails, over the reachable ones, on
#: the 20 random surfaces (issue 10; docs/reach.md: 0 of 706 since the planner's seed
#: searches a clear branch when every branch collides, 19 before).
IK_FAILED_MAX = 0.01
#: Small surfaces with every verdict kind nearby: level at the edge of reach, tilted, and
#: high (links near the table).
CI_SURFACES = (
    Surface((0.42, 0.36), (0.45, -0.75, 0.68)),
    Surface((0.3, 0.3), (0.55, -0.6, 0.85), -0.3, (-0.2, 0.1, 0.97)),
    Surface((0.36, 0.24), (0.36, -0.45, 1.02)),
)


@pytest.fixture(scope="module")
def robot():
    return load_robot()


def test_random_surfaces_deterministic_and_clear():
    a = random_surfaces(12, rng_seed=3)
    b = random_surfaces(12, rng_seed=3)
    assert a == b and random_surfaces(12, rng_seed=4) != a
    s = SurfaceSampler()
    for surf in a:
        lo = min(s.side[0], s.near_side[0])
        assert all(lo - 1e-12 <= v <= s.side[1] + 1e-12 for v in surf.size)
        assert base_clear_of_table(np.zeros(3), PR2_FOOTPRINT, surf, s.base_clearance)
    assert any(surf.normal[2] < math.cos(math.radians(5.0)) for surf in random_surfaces(20))


def test_ci_surfaces_agree(robot):
    rep = measure_agreement(
        robot, get_tool("sponge"), CI_SURFACES, ReachParams(resolution=0.06), rng_seed=0
    )
    assert rep.seeds >= 32
    kinds = {r for s in rep.surfaces for r, n in s.reasons.items() if n}
    assert {"reachable", "out_of_reach"} <= kinds
    assert rep.reachable >= 20 and rep.unreachable >= 20
    print(
        f"sponge: {rep.points} points, R {rep.reachable}, U {rep.unreachable}, "
        f"F {rep.false_unreachable}, ikF {rep.ik_failed}, {rep.seconds:.1f} s"
    )
    assert rep.ik_failed == 0
    assert rep.false_rate_unreachable <= FALSE_UNREACHABLE_MAX


def test_unidirectional_tool_agrees(robot):
    """The squeegee's fixed yaws: the planner IK gets the map's yaw, the reference tries
    every yaw of the map."""
    rep = measure_agreement(
        robot, get_tool("squeegee"), CI_SURFACES[:1], ReachParams(resolution=0.06)
    )
    assert rep.reachable >= 5 and rep.unreachable >= 5
    assert rep.ik_failed == 0
    assert rep.false_rate_unreachable <= FALSE_UNREACHABLE_MAX


def test_measurement_detects_a_weak_map(robot):
    """A map without cold starts and one warm iteration misses points the reference
    reaches: the measurement must see them (it can fail)."""
    weak = ReachParams(
        resolution=0.06, point=PointParams(cold_starts=0, cold_iterations=1, neighbour_iterations=1)
    )
    rep = measure_agreement(robot, get_tool("sponge"), CI_SURFACES[:1], weak, seeds=8)
    assert rep.false_unreachable >= 5
    assert rep.false_by_reason()["reachable"] == 0


def test_planner_check_can_fail(robot):
    tool = get_tool("sponge")
    surf = CI_SURFACES[0]
    far = np.array([1.6, -0.6, 0.68])
    assert not planner_agrees(robot, tool, surf, far, 0.0, IKParams())


@pytest.mark.skipif(not SLOW, reason="set CLEANPLAN_SLOW=1")
def test_twenty_random_surfaces(robot):
    surfaces = random_surfaces(20, rng_seed=0)
    rep = measure_agreement(
        robot, get_tool("sponge"), surfaces, ReachParams(resolution=0.04), seeds=REFERENCE_SEEDS
    )
    fractions = [s.fraction for s in rep.surfaces]
    assert any(f == 1.0 for f in fractions) and any(0.0 < f < 1.0 for f in fractions)
    print(
        f"20 surfaces: {rep.points} points, R {rep.reachable}, U {rep.unreachable}, "
        f"F {rep.false_unreachable} ({rep.false_rate_unreachable:.3%} of U, "
        f"{rep.false_rate_points:.3%} of N), ikF {rep.ik_failed} {rep.ik_failed_by()}, "
        f"{rep.seconds:.0f} s"
    )
    assert rep.ik_failed <= IK_FAILED_MAX * rep.reachable
    assert rep.false_rate_unreachable <= FALSE_UNREACHABLE_MAX


#: Per other bundled robot: a level surface on its table running out of reach, and a
#: tilted one near its workspace (the arms stand on the table they clean, z near 0).
OTHER_ROBOT_SURFACES = {
    "panda": (
        Surface((0.5, 0.5), (0.45, -0.25, 0.0)),
        Surface((0.3, 0.3), (0.35, -0.15, 0.1), 0.2, (-0.2, 0.1, 0.97)),
    ),
    "ur5": (
        Surface((0.6, 0.4), (0.55, -0.20, 0.0)),
        Surface((0.3, 0.3), (0.30, -0.10, 0.1), -0.2, (0.1, -0.2, 0.97)),
    ),
}


@pytest.mark.parametrize("name", sorted(OTHER_ROBOT_SURFACES))
def test_other_robots_agree(name):
    """The reach map of the Panda and the UR5, with their SRDF collision pairs, against
    the planner's IK and the 32-start reference, as for the PR2."""
    rob = load_robot(name)
    rep = measure_agreement(
        rob, get_tool("sponge"), OTHER_ROBOT_SURFACES[name], ReachParams(resolution=0.06)
    )
    print(
        f"{name}: {rep.points} points, R {rep.reachable}, U {rep.unreachable}, "
        f"F {rep.false_unreachable}, ikF {rep.ik_failed}, {rep.seconds:.1f} s"
    )
    assert rep.reachable >= 20 and rep.unreachable >= 5
    assert rep.ik_failed == 0
    assert rep.false_rate_unreachable <= FALSE_UNREACHABLE_MAX


def test_a_collision_the_tracking_cannot_avoid_is_a_disagreement(robot, monkeypatch):
    """solve_ik's CollisionUnavoidable means the planner fails the point (it used to
    escape the measurement)."""
    import planner.reach.agreement as agreement
    from planner.errors import CollisionUnavoidable

    def collide(*args, **kwargs):
        raise CollisionUnavoidable("waypoint 0 (stroke 0)", ("a", "b"), 0.001, 0.002)

    monkeypatch.setattr(agreement, "solve_ik", collide)
    surface = Surface((0.2, 0.2), (0.45, -0.35, 0.65))
    point = np.asarray(surface.origin) + np.array([0.1, 0.1, 0.0])
    assert not planner_agrees(robot, get_tool("sponge"), surface, point, 0.0, IKParams())


#: Seeded random surfaces about the Panda's and the UR5's shoulders: they stand on the
#: table they clean, so the surfaces lie near its height (z = 0).
ARM_ON_TABLE = SurfaceSampler(
    side=(0.2, 0.5),
    height=(-0.05, 0.3),
    distance=(0.45, 1.0),
    bearing=(math.radians(-90.0), math.radians(90.0)),
    near_side=(0.15, 0.3),
    near_distance=(0.3, 0.5),
    near_height=(0.0, 0.15),
)


@pytest.mark.parametrize("name", ["pr2", "panda", "ur5"])
def test_seeded_surfaces_every_map_point_reached_by_solve_ik(name):
    """On seeded random surfaces of each robot, every point the map (the planner's
    collision model) calls reachable is reached by ``solve_ik``, and the false
    "unreachable" verdicts stay within the bound."""
    rob = load_robot(name)
    sampler = SurfaceSampler() if name == "pr2" else ARM_ON_TABLE
    surfaces = random_surfaces(2, rng_seed=1, sampler=sampler, robot=rob)
    rep = measure_agreement(rob, get_tool("sponge"), surfaces, ReachParams(resolution=0.08))
    print(
        f"{name}: {rep.points} points, R {rep.reachable}, U {rep.unreachable}, "
        f"F {rep.false_unreachable}, ikF {rep.ik_failed} {rep.ik_failed_by()}"
    )
    assert rep.reachable >= 10
    assert rep.ik_failed == 0
    assert rep.false_rate_unreachable <= FALSE_UNREACHABLE_MAX
