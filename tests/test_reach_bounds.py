"""The reach-map shortcuts change no answer: the proved reach bound never rejects a pose
some configuration reaches, a map with the shortcut equals the map without it, and the
collision broad phase gives the exact test's verdicts, on real inputs for the PR2, the
Panda and the UR5."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from extraction import Surface
from planner.reach import PointParams, PointSolver, ReachParams, reach_map
from planner.reach.bounds import reach_bound
from planner.reach.collision import CollisionChecker, CollisionParams
from planner.reach.grid import ReachContext
from planner.robot import load_robot
from planner.tools import get_tool

ROBOTS = ("pr2", "panda", "ur5")
#: Random configurations (joint limits ignored) the bound is tested on.
SAMPLES = 1500
#: Random configurations the broad phase is compared with the exact test on, per table.
COLLISION_SAMPLES = 1500
#: Real inputs with points beyond reach, per robot: (tool, surface, resolution [m]).
MAP_CASES = {
    "pr2": ("sweeper", Surface((1.2, 0.8), (0.36, -1.0, 0.72)), 0.06),
    "panda": ("sponge", Surface((0.8, 1.0), (0.15, -0.5, 0.0)), 0.1),
    "ur5": ("sponge", Surface((1.0, 0.2), (0.4, -0.1, 0.0)), 0.1),
}


def _map_arrays(m):
    return {
        "reason": m.reason,
        "theta": m.theta,
        "margin": m.margin,
        "manipulability": m.manipulability,
        "yaw": m.yaw,
    }


@pytest.mark.parametrize("name", ROBOTS)
def test_bound_is_conservative(name):
    """Every sampled configuration's end joint lies within the bound, at the bound's fixed
    offset in the contact frame, and the pose it reaches is never called far."""
    robot = load_robot(name)
    solver = PointSolver(robot, get_tool("sponge").offset, PointParams())
    bound = reach_bound(solver)
    assert bound is not None
    model, data, fid = solver.model, solver.data, solver.fid
    end = model.frames[fid].parentJoint
    rng = np.random.default_rng(7)
    poses, normals, dist = [], [], []
    for theta in rng.uniform(-np.pi, np.pi, (SAMPLES, model.nv)):
        pin.framesForwardKinematics(model, data, solver.config(theta))
        contact = data.oMf[fid]
        offset = (contact.inverse() * data.oMi[end]).translation
        np.testing.assert_allclose(offset, bound.offset, atol=1e-9)
        dist.append(np.linalg.norm(data.oMi[end].translation - bound.shoulder))
        poses.append(contact.translation.copy())
        normals.append(contact.rotation[:, 2].copy())
    assert max(dist) <= bound.radius
    # the bound is not vacuous: the sampled arm gets within 30 % of it
    assert max(dist) > 0.7 * bound.radius
    for p, n in zip(poses, normals, strict=True):
        assert not bound.far(p, n)[0]
    # and far points are rejected: the shoulder pushed out by twice the bound
    far = bound.shoulder + np.array([2.0 * bound.radius + 1.0, 0.0, 0.0])
    assert bound.far(far, np.array([0.0, 0.0, 1.0]))[0]


@pytest.mark.parametrize("name", ROBOTS)
def test_map_same_with_and_without_bound(name):
    """The proof skips only points every start fails at: same map, bit for bit."""
    robot = load_robot(name)
    tool_name, surface, resolution = MAP_CASES[name]
    tool = get_tool(tool_name)
    params = ReachParams(resolution=resolution)
    with_bound = reach_map(robot, tool, surface, params, ReachContext(robot, tool, params, surface))
    ctx = ReachContext(robot, tool, params, surface)
    ctx.bound = None
    without = reach_map(robot, tool, surface, params, ctx)
    assert with_bound.reachable.any() and not with_bound.reachable.all()
    # the bound skipped work (fewer Newton iterations) and changed nothing
    assert with_bound.iterations.sum() < without.iterations.sum()
    a, b = _map_arrays(with_bound), _map_arrays(without)
    for key in a:
        assert np.array_equal(a[key], b[key], equal_nan=key != "reason"), key


#: Per robot: the table of a map and a second placement (``move_table``), both real
#: work areas; random configurations collide with them in part.
TABLES = {
    "pr2": (Surface((2.0, 1.0), (0.36, -1.0, 0.72)), Surface((2.0, 1.0), (0.2, -1.2, 0.8))),
    "panda": (Surface((0.8, 1.0), (0.15, -0.5, 0.0)), Surface((0.8, 1.0), (0.1, -0.4, 0.2))),
    "ur5": (Surface((0.9, 1.0), (0.15, -0.5, 0.0)), Surface((0.9, 1.0), (0.3, -0.3, 0.1))),
}


@pytest.mark.parametrize("name", ROBOTS)
def test_broad_phase_same_verdicts(name):
    """coal's broad phase then the exact test gives the exact test's verdict on every
    pair, before and after the table moves."""
    robot = load_robot(name)
    first, second = TABLES[name]
    fast = CollisionChecker(robot, first)
    exact = CollisionChecker(robot, first, CollisionParams(broad_phase=False))
    assert fast.manager is not None and exact.manager is None
    lo = np.where(robot.continuous, -np.pi, robot.lower)
    hi = np.where(robot.continuous, np.pi, robot.upper)
    rng = np.random.default_rng(11)
    for surface in (first, second):
        fast.move_table(surface)
        exact.move_table(surface)
        qs = [
            robot.to_config(lo + (hi - lo) * rng.random(lo.size)) for _ in range(COLLISION_SAMPLES)
        ]
        want = [exact.collides(q) for q in qs]
        assert [fast.collides(q) for q in qs] == want
        assert 0 < sum(want) < len(want)
