"""The rest pose of robots/pr2.yaml: within the limits less the margin, clear of a table
in front of the base (0.55-0.80 m high, edge 3 cm from the footprint) and of the body at
every torso height, and joined to tool-down lift poses above such tables by
collision-free straight joint-space lines."""

from __future__ import annotations

import numpy as np
import pytest

from extraction import Surface
from planner.reach.collision import CollisionChecker, CollisionParams
from planner.reach.solver import PointParams, PointSolver
from planner.robot import load_robot
from planner.tools import get_tool

EDGE = 0.5 * float(load_robot(None).footprint[0]) + 0.03
HEIGHTS = (0.55, 0.65, 0.72, 0.80)
#: The torso heights: the ends of its soft range (the URDF safety controller's, which the
#: planner holds) and mid-travel [m].
TORSOS = (0.0115, 0.15, 0.305)
#: Clearance of the rest pose itself above the table [m].
REST_CLEARANCE = 0.05
#: Points of each joint-space line checked.
LINE_SAMPLES = 20


def _table(height: float) -> Surface:
    return Surface((1.5, 2.4), (EDGE, -1.2, height))


@pytest.mark.parametrize("torso", TORSOS)
def test_rest_is_clear_of_the_table_and_body(torso):
    robot = load_robot(None, torso=torso)
    lim = ~robot.continuous
    assert np.all(robot.rest[lim] >= robot.lower[lim] + robot.position_margin)
    assert np.all(robot.rest[lim] <= robot.upper[lim] - robot.position_margin)
    for h in HEIGHTS:
        checker = CollisionChecker(robot, _table(h), CollisionParams(clearance=REST_CLEARANCE))
        assert checker.colliding_pairs(robot.to_config(robot.rest)) == [], h


def test_old_rest_would_fail():
    robot = load_robot(None)
    checker = CollisionChecker(robot, _table(0.72), CollisionParams(clearance=0.0))
    old = np.array([-0.5, 0.3, -1.4, -1.6, 0.0, -1.1, 0.0])
    assert ("r_upper_arm_link_0", "table") in checker.colliding_pairs(robot.to_config(old))


def test_lines_to_lift_poses_are_clear():
    robot = load_robot(None)
    rest = robot.rest
    solver = PointSolver(robot, get_tool("sponge").offset, PointParams())
    n, basis = np.array([0.0, 0.0, 1.0]), np.eye(3)[:2]
    lines = 0
    for h in (0.55, 0.72, 0.80):
        checker = CollisionChecker(robot, _table(h), CollisionParams(clearance=0.01))
        for x in (EDGE + 0.03, EDGE + 0.3):
            for y in (-0.5, -0.2, 0.1):
                sol = solver.solve(rest, np.array([x, y, h + 0.05]), n, basis, None, 80)
                if not sol.converged:
                    continue
                lines += 1
                for u in np.linspace(0.0, 1.0, LINE_SAMPLES):
                    q = robot.to_config(rest + u * (sol.theta - rest))
                    assert not checker.collides(q), (h, x, y, u)
    assert lines >= 12
