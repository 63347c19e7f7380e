"""The collision-aware seed (planner.ik.seed_clear): when every branch of the collision-blind
seed holds a pair inside its margin, a clear branch is searched and tried first; where a
branch is clear the seed is the collision-blind one, byte for byte."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from extraction import Surface
from planner.errors import CollisionUnavoidable
from planner.ik import IKParams, solve_ik
from planner.ik.branches import branches
from planner.ik.seed_clear import solve_clear_pose
from planner.ik.targets import make_targets
from planner.ik.tracking import OMNIDIRECTIONAL, _Problem
from planner.reach.agreement import point_path
from planner.reach.scene import SceneChecker
from planner.robot import load_robot
from planner.tools import get_tool

#: Surface 10 of ``random_surfaces(20, 0)`` (level, 0.53 m high, behind the PR2's right
#: shoulder) and two of its points: FAR, which the reach map at 4 cm calls reachable, and
#: NEAR, (0.30, 0.50) m in the surface frame, between the map's points. Every branch of
#: the collision-blind seed keeps ``r_upper_arm_link`` 1-10 mm inside its 2 mm margin to
#: the ``torso_lift_link`` hull there. At NEAR, pushing a colliding branch out finds a
#: clear one; at FAR every such push stalls at the margin off the goal and the clear
#: branch comes from the starts (at the upper arm roll's soft upper limit, 0.65 rad, less
#: its margin). (Inside the soft limits the former NEAR, [-0.0969, -0.7415], is out of
#: reach, and the former FAR, [0.0315, -0.7061], has no clear branch.)
SURFACE = Surface(
    (0.5076552339572469, 0.7574625324782038),
    (-0.5337599220079589, -0.9591217020075389, 0.5333450043835507),
    -0.9782292536523989,
)
NEAR = np.array([0.04854262153067168, -0.9287284825590946, 0.5333450043835507])
FAR = np.array([0.14958974076370546, -0.8815325149101586, 0.5333450043835507])
#: A point of the sample training surface (README: every demo plans there), clear at once.
CLEAR_SURFACE = Surface((0.3, 0.4), (0.38, -0.5, 0.65))
CLEAR_POINT = np.array([0.5, -0.3, 0.65])


@pytest.fixture(scope="module")
def robot():
    return load_robot()


@pytest.fixture(scope="module")
def sponge():
    return get_tool("sponge")


def _branches(robot, tool, surface, point, params):
    """(seeds of the one-waypoint contact path at ``point``, the problem)."""
    path = point_path(point, np.asarray(surface.rotation), surface, OMNIDIRECTIONAL)
    prob = _Problem(robot, np.asarray(tool.offset, dtype=float), params, OMNIDIRECTIONAL, surface)
    targets = make_targets(path, params)
    return branches(prob, targets, 0, robot), prob


def _reaches(robot, tool, theta, point, surface, params):
    """True when theta puts the contact frame at ``point`` within the contact and tilt
    tolerances (forward kinematics, independent of the IK's own error check)."""
    p, rot = robot.fk(theta, tool.offset)
    n = np.asarray(surface.normal)
    tilt = math.acos(min(1.0, float(rot[:, 2] @ n)))
    return (
        abs(float(n @ (p - point))) <= params.contact_tolerance
        and float(np.linalg.norm(p - point)) <= params.path_tolerance + params.contact_tolerance
        and tilt <= params.tilt_tolerance
    )


@pytest.mark.parametrize("point", [NEAR, FAR], ids=["from-branches", "from-starts"])
def test_every_blind_branch_collides_and_the_clear_seed_is_clear(robot, sponge, point):
    params = IKParams()
    checker = SceneChecker(robot, SURFACE, params)  # coal, independent of the scene's query
    blind, _ = _branches(robot, sponge, SURFACE, point, replace(params, seed_clearance=False))
    assert blind and all(checker.collides(robot.to_config(s.theta)) for s in blind)
    assert {("torso_lift_link", "r_upper_arm_link")} >= {
        tuple(sorted(p, reverse=True))
        for s in blind[:3]
        for p in checker.colliding_pairs(robot.to_config(s.theta))
    }
    seeds, prob = _branches(robot, sponge, SURFACE, point, params)
    # Which way the search found it: pushing a colliding branch out (NEAR) or only from
    # the starts (FAR).
    goal = (point, np.asarray(SURFACE.rotation), True, params.seed_iterations)
    pushed = [
        solve_clear_pose(
            prob.solver,
            prob.collision,
            prob.limits,
            s.theta,
            *goal,
            prob.trust,
            prob.collision_trust,
        )[2]
        for s in blind
    ]
    assert any(pushed) == (point is NEAR)
    first = seeds[0].theta
    assert not checker.collides(robot.to_config(first))
    assert prob.collision.scene.clearance(robot.to_config(first))[0] >= 0.0
    assert _reaches(robot, sponge, first, point, SURFACE, params)
    assert np.all(robot.within_limits(first, robot.position_margin - 1e-9))
    # The colliding branches stay behind the clear ones, as the fallback.
    tail = [s.theta.tobytes() for s in seeds[-len(blind) :]]
    assert tail == [s.theta.tobytes() for s in blind]


def test_solve_ik_reaches_the_point_that_failed_in_collision(robot, sponge):
    params = IKParams()
    path = point_path(NEAR, np.asarray(SURFACE.rotation), SURFACE, OMNIDIRECTIONAL)
    with pytest.raises(CollisionUnavoidable):
        solve_ik(path, robot, sponge.offset, replace(params, seed_clearance=False))
    res = solve_ik(path, robot, sponge.offset, params)
    assert res.errors.contact_distance[0] <= params.contact_tolerance
    checker = SceneChecker(robot, SURFACE, params)
    assert not checker.collides(robot.to_config(res.path.angles[0]))
    again = solve_ik(path, robot, sponge.offset, params)  # deterministic
    assert again.path.angles.tobytes() == res.path.angles.tobytes()


def test_a_clear_branch_leaves_the_seed_as_it_was(robot, sponge):
    params = IKParams()
    on, _ = _branches(robot, sponge, CLEAR_SURFACE, CLEAR_POINT, params)
    off, _ = _branches(
        robot, sponge, CLEAR_SURFACE, CLEAR_POINT, replace(params, seed_clearance=False)
    )
    checker = SceneChecker(robot, CLEAR_SURFACE, params)
    assert not checker.collides(robot.to_config(on[0].theta))
    assert [s.theta.tobytes() for s in on] == [s.theta.tobytes() for s in off]
    assert [s.score for s in on] == [s.score for s in off]


def test_the_nlp_seed_puts_its_clear_branch_first_without_a_search(robot, sponge):
    """``seed_method="nlp"`` (IPOPT seeds) at NEAR: unlike the Newton seed, some of its
    branches are clear there, so the clear search does not run (seeds identical with and
    without ``seed_clearance``) and a clear branch goes first."""
    params = IKParams(seed_method="nlp")
    checker = SceneChecker(robot, SURFACE, params)
    off, _ = _branches(robot, sponge, SURFACE, NEAR, replace(params, seed_clearance=False))
    on, _ = _branches(robot, sponge, SURFACE, NEAR, params)
    hits = [checker.collides(robot.to_config(s.theta)) for s in on]
    assert not hits[0] and any(hits)  # clear first, colliding ones behind
    assert hits == sorted(hits)
    assert [s.theta.tobytes() for s in on] == [s.theta.tobytes() for s in off]
    assert _reaches(robot, sponge, on[0].theta, NEAR, SURFACE, params)
