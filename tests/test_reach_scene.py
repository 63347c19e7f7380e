"""The reach map's collision test (planner.reach.scene) is the planner's collision scene:
the same verdict as ``CollisionScene.clearance(q) < 0`` (the hulls, pairs and margins the
planner's tracking holds) on random and on boundary configurations of the three bundled
robots, its table where the planner's scene puts it, and the map's reachable solutions
clear in that scene."""

from __future__ import annotations

import math

import numpy as np
import pytest

from extraction import Surface
from planner.errors import InvalidConfig
from planner.ik import IKParams
from planner.reach import ReachParams, reach_map
from planner.reach.scene import SceneChecker, planning_scene
from planner.robot import load_robot
from planner.tools import get_tool

#: A surface in each robot's work area (the Panda and the UR5 stand on theirs).
SURFACES = {
    "pr2": Surface((0.6, 0.5), (0.38, -0.6, 0.72)),
    "panda": Surface((0.5, 0.5), (0.25, -0.25, 0.0)),
    "ur5": Surface((0.5, 0.4), (0.25, -0.2, 0.0)),
}
#: Random configurations and bisected boundary configurations per robot [-].
RANDOM, BOUNDARY = 300, 40
#: How far inside the margin a boundary configuration may be called clear [m] (none:
#: coal's collision test with a security margin is conservative there) and how far
#: outside it may be called in collision (GJK's tolerance).
HAIR = 1e-6


def _angles(robot, count, seed):
    lo = np.where(robot.continuous, -math.pi, robot.lower)
    hi = np.where(robot.continuous, math.pi, robot.upper)
    return lo + (hi - lo) * np.random.default_rng(seed).random((count, robot.nv))


@pytest.mark.parametrize("name", sorted(SURFACES))
def test_same_verdicts_as_the_planners_scene(name):
    robot = load_robot(name)
    surface = SURFACES[name]
    ik = IKParams()
    checker = SceneChecker(robot, surface, ik)
    scene = planning_scene(robot, surface, ik)
    assert len(checker.pairs) == int(np.isfinite(scene.required).sum())

    def slack(theta):
        """The least ``distance - required`` of the pairs within 1 mm of their margin [m]
        (+inf when none is), from the scene's exact coal distances."""
        prox = scene.query(robot.to_config(theta), 1e-3)
        return float(np.min(prox.distance - scene.required[prox.pair], initial=np.inf))

    thetas = _angles(robot, RANDOM, seed=1)
    fast = np.array([checker.collides(robot.to_config(t)) for t in thetas])
    exact = np.array([slack(t) < 0.0 for t in thetas])
    assert np.array_equal(fast, exact)
    assert 0 < exact.sum() < len(exact)  # both verdicts occur
    # Boundary: bisect between a clear and a colliding configuration to the margin.
    clear, hit = thetas[~exact], thetas[exact]
    for i in range(BOUNDARY):
        a, b = clear[i % len(clear)], hit[(7 * i) % len(hit)]
        for _ in range(30):
            m = 0.5 * (a + b)
            a, b = (a, m) if slack(m) < 0.0 else (m, b)
        for t in (a, b):
            s = slack(t)
            says = checker.collides(robot.to_config(t))
            assert says == (s < 0.0) or (says and s < HAIR), (i, s, says)


def test_colliding_pairs_name_the_pair():
    robot = load_robot()
    surface = SURFACES["pr2"]
    checker = SceneChecker(robot, surface)
    for t in _angles(robot, 50, seed=2):
        q = robot.to_config(t)
        pairs = checker.colliding_pairs(q)
        assert bool(pairs) == checker.collides(q)
        assert set(pairs) <= set(checker.pairs)


def test_table_moves_where_the_planners_scene_puts_it():
    robot = load_robot()
    first = SURFACES["pr2"]
    second = Surface(first.size, (0.45, -0.5, 0.62), 0.2)
    moved = SceneChecker(robot, first)
    moved.move_table(second)
    fresh = SceneChecker(robot, second)
    placement = moved.geom.geometryObjects[moved.table_id].placement
    assert placement.isApprox(planning_scene(robot, second, IKParams()).table_pose, 1e-12)
    # the first checker is unchanged by the second's table (each copies the template)
    assert not placement.isApprox(
        SceneChecker(robot, first).geom.geometryObjects[moved.table_id].placement
    )
    for t in _angles(robot, 200, seed=3):
        q = robot.to_config(t)
        assert moved.collides(q) == fresh.collides(q)
    with pytest.raises(InvalidConfig):
        moved.move_table(Surface((0.3, 0.3), (0.4, -0.5, 0.7)))


def test_margins_come_from_the_ik_params():
    """A larger collision margin refuses more: the map holds the IK's numbers."""
    robot = load_robot()
    surface = SURFACES["pr2"]
    loose = SceneChecker(robot, surface, IKParams(collision_margin=0.0, self_collision_margin=0.0))
    strict = SceneChecker(robot, surface, IKParams(collision_margin=0.1))
    qs = [robot.to_config(t) for t in _angles(robot, 300, seed=4)]
    n_loose = sum(loose.collides(q) for q in qs)
    n_strict = sum(strict.collides(q) for q in qs)
    assert all(strict.collides(q) for q in qs if loose.collides(q))
    assert n_strict > n_loose


@pytest.mark.parametrize("name", sorted(SURFACES))
def test_map_solutions_clear_in_the_planners_scene(name):
    """Every reachable point's solution keeps every pair at its margin, measured by the
    planner's own scene (its exact coal distances)."""
    robot = load_robot(name)
    surface = SURFACES[name]
    m = reach_map(robot, get_tool("sponge"), surface, ReachParams(resolution=0.05))
    assert m.reachable.sum() >= 10
    scene = planning_scene(robot, surface, IKParams())
    for k in np.flatnonzero(m.reachable):
        assert scene.clearance(robot.to_config(m.theta[k]))[0] >= -HAIR, k
