"""The planning collision scene and the collision-avoidance constraint of the tracking QP."""

from __future__ import annotations

import math

import numpy as np
import pytest

from extraction import Surface
from planner.errors import CollisionUnavoidable
from planner.ik import IKParams, solve_ik
from planner.ik.collision_scene import TABLE, CollisionScene
from planner.ik.constraints import CollisionAvoidance
from planner.ik.constraints.base import Step
from planner.path import SurfacePath
from planner.robot import load_robot

SURFACES = {
    "pr2": Surface(size=(0.3, 0.4), origin=(0.38, -0.5, 0.65), yaw=0.0),
    "panda": Surface(size=(0.3, 0.4), origin=(0.3, -0.2, 0.0), yaw=0.0),
    "ur5": Surface(size=(0.3, 0.4), origin=(0.30, -0.10, 0.0), yaw=0.0),
}
SPONGE = np.array([0.0, 0.0, 0.12, 1.0, 0.0, 0.0, 0.0])


def _random_angles(robot, rng):
    lo = np.where(np.isfinite(robot.lower), robot.lower, -math.pi)
    hi = np.where(np.isfinite(robot.upper), robot.upper, math.pi)
    return rng.uniform(lo, hi)


def _step(theta):
    """A Step carrying only what the collision constraint reads (angles, Jacobian width)."""
    eye = np.eye(3)
    return Step(
        theta, None, 0.0, np.zeros(3), eye, np.zeros((6, theta.size)), np.zeros(3), eye, True
    )


@pytest.mark.parametrize("name", ["pr2", "panda", "ur5"])
def test_distance_gradient_matches_finite_differences(name):
    """n . (J_b(p_b) - J_a(p_a)) is the derivative of coal's distance, for the table and
    the self pairs, on random configurations (pairs apart: the margin keeps them so)."""
    robot = load_robot(name)
    scene = CollisionScene(robot, SURFACES[name], 0.02)
    rng = np.random.default_rng(7)
    h = 1e-6
    checked = 0
    kinds = set()
    for _ in range(12):
        theta = _random_angles(robot, rng)
        prox = scene.query(robot.to_config(theta), 0.3)
        grads = scene.gradients(prox)
        table = scene.pairs[prox.pair, 1] == TABLE
        apart = prox.distance > 1e-3
        table, self_ = table & apart, ~table & apart
        picked = [*np.flatnonzero(table)[:2], *np.flatnonzero(self_)[:2]]
        for r in picked:
            k = int(prox.pair[r])
            fd = np.empty(robot.nv)
            for j in range(robot.nv):
                e = np.zeros(robot.nv)
                e[j] = h
                scene.place(robot.to_config(theta + e))
                up = scene.distance(k)[0]
                scene.place(robot.to_config(theta - e))
                fd[j] = (up - scene.distance(k)[0]) / (2 * h)
            np.testing.assert_allclose(grads[r], fd, atol=1e-5, err_msg=str(scene.pair_links(k)))
            kinds.add("table" if scene.pairs[k, 1] == TABLE else "self")
            checked += 1
    assert checked >= 10
    assert kinds == {"table", "self"}


def test_broad_phase_bound_never_exceeds_the_distance():
    robot = load_robot("panda")
    scene = CollisionScene(robot, SURFACES["panda"], 0.02)
    rng = np.random.default_rng(3)
    for _ in range(10):
        scene.place(robot.to_config(_random_angles(robot, rng)))
        bounds = scene.bounds()
        for k in range(len(scene.pairs)):
            assert bounds[k] <= scene.distance(k)[0] + 1e-9


def test_pairs_in_contact_at_rest_are_excluded_and_the_rest_pose_is_clear():
    """The UR5's flange box is 19.8 mm from wrist 2 in every pose: not a planning pair;
    every other pair keeps the margin at rest."""
    robot = load_robot("ur5")
    scene = CollisionScene(robot, None, 0.02)
    assert ("wrist_2_link", "ee_link") in scene.excluded
    slack, _ = scene.clearance(robot.to_config(robot.rest))
    assert slack >= 0.0


@pytest.fixture(scope="module")
def panda_constraint():
    robot = load_robot("panda")
    scene = CollisionScene(robot, SURFACES["panda"], 0.02, 1e-3)
    # A wide activation, so that the table pairs of this pose are measured.
    c = CollisionAvoidance(scene, robot.to_config, 0.5, 0.5, 1e-3, 4)
    theta = np.array([0.0, 0.6, 0.0, -1.6, 0.0, 2.2, 0.8])
    return robot, scene, c, theta


def _closest_table_pair(scene, prox):
    return next(r for r in range(prox.pair.size) if scene.pairs[prox.pair[r], 1] == TABLE)


@pytest.mark.parametrize(
    "offset, sign", [(0.0, 0), (-2e-4, 1), (2e-4, -1)], ids=["at", "inside", "outside"]
)
def test_rows_at_the_margin_edges(panda_constraint, offset, sign):
    """The row's bound is -gain (d - d_s - tol) / tol: zero when the pair is exactly one
    tolerance above its requirement, positive (pushed out) just inside, negative (may
    close in) just outside; filler rows are unbounded."""
    robot, scene, c, theta = panda_constraint
    saved = scene.required.copy()
    try:
        prox = c.proximity(theta)
        r = _closest_table_pair(scene, prox)
        k = int(prox.pair[r])
        d = float(prox.distance[r])
        scene.required[:] = -np.inf
        scene.required[k] = d - c.tol - offset
        c.reset()
        rows = c.inequalities(_step(theta))
        expected = -c.gain * ((d - scene.required[k]) / c.tol - 1.0)
        assert rows.lower[0] == pytest.approx(expected, abs=1e-9)
        assert np.sign(round(rows.lower[0], 9)) == sign
        np.testing.assert_allclose(rows.matrix[0], scene.gradients(prox)[r] / c.tol)
        assert np.all(np.isneginf(rows.lower[1:])) and np.all(np.isposinf(rows.upper))
        assert c.violation(_step(theta)) == pytest.approx(-c.tol - offset, abs=1e-12)
    finally:
        scene.required[:] = saved
        c.reset()


def _panda_line(z_contact: float, n: int = 40) -> SurfacePath:
    """A short contact stroke on the Panda's surface, tool pointing down."""
    a = np.array([0.40, -0.10, z_contact])
    pos = a + np.linspace(0.0, 0.06, n)[:, None] * np.array([0.0, 1.0, 0.0])
    quat = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))  # contact z = world z (the normal)
    return SurfacePath(
        pos,
        quat,
        np.ones(n, bool),
        np.zeros(n, int),
        surface=Surface(size=(0.3, 0.4), origin=(0.3, -0.2, z_contact), yaw=0.0),
        tool_class="omnidirectional",
    )


def test_a_tool_too_short_for_the_margin_raises_the_typed_error():
    """With a 1 cm tool the Panda's fingers cannot stay 2 cm above the table: the IK names
    the waypoint and the links instead of handing over a path into the table, and the
    same path is tracked (into the margin) with the avoidance off."""
    robot = load_robot("panda")
    path = _panda_line(0.0)
    short = np.array([0.0, 0.0, 0.01, 1.0, 0.0, 0.0, 0.0])
    free = solve_ik(path, robot, short, IKParams(avoid_collisions=False))
    scene = CollisionScene(robot, path.surface, 0.02)
    slack = min(scene.clearance(robot.to_config(t))[0] for t in free.path.angles)
    assert slack < -0.005
    # At the default 0.4 mm contact band the tracking's iteration budget runs out first
    # and the error is an UnreachableWaypoint at waypoint 0 (surface_contact 49 mm off,
    # still typed, exit 4); at 0.5 mm the pair at its margin is what it names.
    with pytest.raises(CollisionUnavoidable) as info:
        solve_ik(path, robot, short, IKParams(contact_tolerance=0.5e-3))
    exc = info.value
    assert exc.exit_code == 4
    assert "table" in exc.links and exc.index is not None
    # The pair is inside its margin, or within the two tolerances the damper rows leave
    # (what stops a step there: ``_Problem.collision_error``). Which waypoint's failure
    # is reported depends on coal's last digits (they vary with the process's history).
    tol = IKParams().collision_tolerance
    assert exc.distance < exc.required + 2.0 * tol
    assert exc.required == pytest.approx(0.02)
    assert "waypoint" in str(exc) and "mm apart" in str(exc)


def test_tracking_keeps_the_margin_at_every_waypoint():
    robot = load_robot("panda")
    path = _panda_line(0.0)
    res = solve_ik(path, robot, SPONGE, IKParams())
    scene = CollisionScene(robot, path.surface, 0.02, 1e-3)
    for theta in res.path.angles:
        assert scene.clearance(robot.to_config(theta))[0] >= -1e-3


@pytest.mark.parametrize("name", ["pr2", "panda", "ur5"])
def test_motion_bound_never_exceeds_the_change_of_distance(name):
    """|d(theta2) - d(theta1)| <= w_k . |theta2 - theta1| for every pair (the bound that
    lets a query skip the kinematics when no pair can have come near; a joint that moves
    both objects of a pair has weight 0)."""
    robot = load_robot(name)
    scene = CollisionScene(robot, SURFACES[name], 0.02)
    weights = scene._pair_weights()
    rng = np.random.default_rng(11)
    for _ in range(6):
        a = _random_angles(robot, rng)
        b = a + rng.normal(0.0, 0.2, robot.nv)
        scene.place(robot.to_config(a))
        da = np.array([scene.distance(k)[0] for k in range(len(scene.pairs))])
        scene.place(robot.to_config(b))
        db = np.array([scene.distance(k)[0] for k in range(len(scene.pairs))])
        assert np.all(np.abs(db - da) <= weights @ np.abs(b - a) + 1e-9)


@pytest.mark.parametrize("name", ["pr2", "panda", "ur5"])
def test_gradient_weights_bound_every_gradient_entry(name):
    """|n . (J_b(p_b) - J_a(p_a))|_j <= gradient_weights[k, j] for every measured pair
    (the bound that lets a step QP skip the collision rows it proves)."""
    robot = load_robot(name)
    scene = CollisionScene(robot, SURFACES[name], 0.02)
    rng = np.random.default_rng(3)
    seen = 0
    for _ in range(10):
        prox = scene.query(robot.to_config(_random_angles(robot, rng)), 0.3)
        grads = np.abs(scene.gradients(prox))
        assert np.all(grads <= scene.gradient_weights[prox.pair] + 1e-12)
        seen += prox.pair.size
    assert seen > 0


@pytest.mark.parametrize("name", ["pr2", "panda"])
def test_a_proved_step_meets_every_collision_row(name):
    """Where CollisionAvoidance.proves a step, the rows built at that state hold at it;
    random steps of several sizes, some proved and some not."""
    robot = load_robot(name)
    scene = CollisionScene(robot, SURFACES[name], 0.02, 1e-3)
    c = CollisionAvoidance(scene, robot.to_config, 0.05, 0.5, 1e-3, 8, 0.05)
    rng = np.random.default_rng(9)
    proved = refused = 0
    for _ in range(40):
        theta = _random_angles(robot, rng)
        step = _step(theta)
        c.reset()
        if not c.slack(step)[0].size:
            continue
        rows = c.inequalities(step)
        for size in (1e-4, 1e-3, 1e-2, 1e-1):
            dq = rng.normal(0.0, size, robot.nv)
            if c.proves(step, dq):
                proved += 1
                assert np.all(rows.matrix @ dq >= rows.lower - 1e-9)
            else:
                refused += 1
    assert proved > 0 and refused > 0


@pytest.mark.parametrize("name", ["pr2", "panda"])
def test_proves_at_the_edge_of_each_row(name):
    """A step that brings the closest pair's row to its bound, a hair (1e-6 of a
    tolerance) above or below it: proves is True exactly when every row holds, also
    where the gradient-weight bound is too coarse to prove it (the rows' own level)."""
    robot = load_robot(name)
    scene = CollisionScene(robot, SURFACES[name], 0.02, 1e-3)
    c = CollisionAvoidance(scene, robot.to_config, 0.05, 0.5, 1e-3, 8, 0.05)
    rng = np.random.default_rng(11)
    fine = coarse = failed = 0
    for _ in range(60):
        theta = _random_angles(robot, rng)
        step = _step(theta)
        c.reset()
        slack, pairs = c.slack(step)
        if not slack.size:
            continue
        rows = c.inequalities(step)
        g, bound = rows.matrix[0], rows.lower[0]
        for edge in (1e-6, -1e-6):
            dq = (bound + edge) * g / float(g @ g)
            holds = bool(np.all(rows.matrix @ dq >= rows.lower))
            assert c.proves(step, dq) == holds
            if not holds:
                failed += 1
                continue
            need = scene.gradient_weights[pairs] @ np.abs(dq)
            if np.any(need > c.gain * (slack - c.tol)):
                coarse += 1  # only the rows' own level proves this step
            else:
                fine += 1
    assert coarse > 0 and failed > 0
