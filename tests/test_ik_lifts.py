"""Lowered lifts and the seed at the first contact waypoint (planner.ik.lifts, tracking)."""

from __future__ import annotations

import numpy as np
import pytest

from extraction import Surface
from planner.errors import UnreachableWaypoint
from planner.ik import IKParams, solve_ik
from planner.ik.lifts import lift_height, lowered_goals
from planner.path import SurfacePath
from planner.robot import load_robot

SPONGE = np.array([0.0, 0.0, 0.12, 1.0, 0.0, 0.0, 0.0])
SURFACE = Surface((0.2, 0.2), (0.42, -0.45, 0.65), 0.0, (0.0, 0.0, 1.0))


def stroke_with_lifts(height: float, n: int = 12) -> SurfacePath:
    """One 5.5 cm contact stroke on SURFACE with a lift ``height`` [m] above each end."""
    pos = np.tile([0.5, -0.40, 0.65], (n, 1))
    pos[:, 0] += np.arange(n) * 0.005
    pos = np.vstack([pos[:1] + [0, 0, height], pos, pos[-1:] + [0, 0, height]])
    contact = np.r_[False, np.ones(n, bool), False]
    stroke = np.r_[-1, np.zeros(n, int), -1]
    quat = np.tile([0.0, 0.0, 0.0, 1.0], (n + 2, 1))
    return SurfacePath(pos, quat, contact, stroke, surface=SURFACE, tool_class="omnidirectional")


def test_lowered_goals_halve_the_height_down_to_the_floor():
    tilted = Surface((0.2, 0.2), (0.0, 0.0, 0.0), 0.0, (0.0, 0.6, 0.8))
    n = np.asarray(tilted.normal)
    p = tilted.to_world(np.array([[0.05, 0.05, 0.05]]))[0]
    assert lift_height(tilted, p) == pytest.approx(0.05)
    goals = lowered_goals(tilted, p, 3, 0.01)
    assert [lift_height(tilted, g) for g in goals] == pytest.approx([0.025, 0.0125, 0.01])
    for g in goals:  # straight down the normal: the in-plane position stays
        assert np.allclose(np.cross(g - p, n), 0.0, atol=1e-12)
    assert len(lowered_goals(tilted, p, 1, 0.01)) == 1
    assert lowered_goals(tilted, p, 0, 0.01) == []
    assert lowered_goals(tilted, p - 0.045 * n, 3, 0.01) == []  # already at 5 mm
    assert lowered_goals(None, p, 3, 0.01) == []


@pytest.fixture(scope="module")
def robot():
    return load_robot()


def test_a_lift_out_of_reach_is_lowered_and_the_contact_is_kept(robot):
    # 0.99 m high with the sponge down: out of the PR2's reach inside its soft limits (it
    # reaches about 0.20 m above SURFACE), and halved once to 0.17 m it is in reach
    path = stroke_with_lifts(0.34)
    with pytest.raises(UnreachableWaypoint) as exc:
        solve_ik(path, robot, SPONGE, IKParams(lift_retries=0))
    assert exc.value.index == 0 and exc.value.stroke == -1
    # No start reaches the raised first waypoint: only the seed at the first contact
    # waypoint (and the lift lowered on the way back up) finds the branch.
    with pytest.raises(UnreachableWaypoint):
        solve_ik(path, robot, SPONGE, IKParams(max_reseeds=0))
    res = solve_ik(path, robot, SPONGE)
    assert res.lowered == 2
    pos, _ = robot.fk_many(res.path.angles, SPONGE)
    heights = SURFACE.to_surface(pos)[:, 2]
    assert heights[0] == pytest.approx(0.17, abs=5e-3)  # halved once
    assert heights[-1] == pytest.approx(0.17, abs=5e-3)
    assert np.max(np.abs(heights[1:-1])) <= IKParams().contact_tolerance
    assert all(np.all(robot.within_limits(a)) for a in res.path.angles)


def test_a_reachable_lift_is_not_lowered(robot):
    res = solve_ik(stroke_with_lifts(0.05), robot, SPONGE)
    assert res.lowered == 0 and res.branch == 0
