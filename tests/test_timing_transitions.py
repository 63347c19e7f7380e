"""Ruckig transitions: jerk-limited rest-to-rest legs on the dt grid, validation, clearance hook."""

from __future__ import annotations

import numpy as np
import pytest

from planner.errors import TimingInfeasible
from planner.timing import Limits, TimingParams, time_transition

NAMES = tuple(f"j{i}" for i in range(7))
VEL = np.array([2.0, 2.0, 2.0, 2.0, 3.0, 3.0, 3.0])
ACC = np.array([1.5, 1.5, 2.0, 2.0, 3.0, 3.0, 3.0])
JERK = 10.0 * ACC
START = np.array([-0.2, 0.4, -1.0, -1.2, 0.1, -0.8, 0.2])
LIFT = np.array([0.0, -0.08, 0.0, 0.1, 0.0, 0.02, 0.0])
GOAL = START + np.array([0.5, 0.1, -0.2, 0.3, 0.0, 0.1, -1.0])


def limits(vel=VEL, acc=ACC, jerk=JERK) -> Limits:
    return Limits(NAMES, vel, acc, jerk)


def resample(legs, period=1e-3):
    out = []
    for leg in legs:
        t = np.arange(int(round(leg.duration / period)) + 1) * period
        out.append((t, *leg.evaluate(t)))
    return out


def test_legs_are_rest_to_rest_on_the_grid_and_within_limits():
    via = np.vstack([START + LIFT, GOAL + LIFT])
    legs = time_transition(START, via, GOAL, limits(), TimingParams(), segment=2)
    assert len(legs) == 3
    pts = [START, START + LIFT, GOAL + LIFT, GOAL]
    h = 1e-3
    for k, (_t, q, qd, qdd, contact) in enumerate(resample(legs, h)):
        assert legs[k].kind == "transition" and legs[k].segment == 2
        # ends exactly on the dt grid, and is still moving half a period before its end
        steps = legs[k].duration / 0.01
        assert abs(steps - round(steps)) < 1e-9
        assert np.abs(legs[k].evaluate(np.array([legs[k].duration - 0.005]))[1]).max() > 0.0
        np.testing.assert_allclose(q[0], pts[k], atol=1e-9)
        np.testing.assert_allclose(q[-1], pts[k + 1], atol=1e-9)
        np.testing.assert_allclose(qd[[0, -1]], 0.0, atol=1e-9)
        np.testing.assert_allclose(qdd[[0, -1]], 0.0, atol=1e-9)
        assert not contact.any()
        assert np.all(np.abs(qd) <= 1.001 * VEL)
        assert np.all(np.abs(qdd) <= 1.001 * ACC)
        jerk = np.diff(qdd, axis=0) / h  # mean jerk over each step: bounded by the jerk limit
        assert np.all(np.abs(jerk) <= 1.001 * JERK)
        # phase synchronization: the leg stays on the joint-space segment between waypoints
        d = pts[k + 1] - pts[k]
        along = (q - pts[k]) @ d / (d @ d)
        np.testing.assert_allclose(q, pts[k] + along[:, None] * d[None, :], atol=1e-9)


def test_duplicate_via_points_are_dropped():
    legs = time_transition(START, np.vstack([START, GOAL]), GOAL, limits(), TimingParams(), 0)
    assert len(legs) == 1


def test_zero_velocity_limit_raises_timing_infeasible_from_ruckig():
    vel = VEL.copy()
    vel[0] = 0.0
    with pytest.raises(TimingInfeasible, match="ruckig") as err:
        time_transition(START, np.zeros((0, 7)), GOAL, limits(vel=vel), TimingParams(), segment=4)
    assert err.value.segment == 4


def test_negative_jerk_fails_ruckig_input_validation():
    jerk = JERK.copy()
    jerk[3] = -1.0
    with pytest.raises(TimingInfeasible, match="jerk") as err:
        time_transition(START, np.zeros((0, 7)), GOAL, limits(jerk=jerk), TimingParams(), 6)
    assert "DoF 3" in err.value.status


def test_min_height_hook_rejects_a_dip_below_the_surface():
    # height of the tool: positive while joint 0 stays below START[0] + 0.2
    def height(q):
        return START[0] + 0.2 - q[:, 0]

    with pytest.raises(TimingInfeasible, match="below the surface") as err:
        time_transition(START, np.zeros((0, 7)), GOAL, limits(), TimingParams(), 2, height)
    assert err.value.segment == 2

    def clear(q):
        return 0.1 + 0.0 * q[:, 0]

    assert (
        len(time_transition(START, np.zeros((0, 7)), GOAL, limits(), TimingParams(), 2, clear)) == 1
    )


def test_regression_ruckig_step1_error_on_a_rest_to_rest_leg_is_retried(monkeypatch):
    """Ruckig 0.19 raised 'error in step 1, dof: 1' for this valid rest-to-rest leg with
    the PR2's nominal limits when the joints were timed together; the leg is now one
    parameter along its line, which times it, and a solver error is still retried with
    limits 0.1 % lower (here a Ruckig that fails its first calculate)."""
    from ruckig import Ruckig, RuckigError

    from planner.errors import TimingInfeasible
    from planner.timing import Limits, TimingParams, transitions

    names = tuple(f"j{k}" for k in range(7))
    limits = Limits(
        names,
        np.array([2.088, 2.082, 3.27, 3.3, 3.6, 3.078, 3.6]),
        np.array([1.5, 1.5, 2.0, 2.0, 3.0, 3.0, 3.0]),
        np.array([15.0, 15.0, 20.0, 20.0, 30.0, 30.0, 30.0]),
    )
    start = np.array(
        [-0.2, 0.26999999999999996, -1.3858879991940132, -1.3, 0.05, -1.2216146836547144, 0.3]
    )
    goal = np.array([-0.5, 0.3, -1.4, -1.6, 0.0, -1.1, 0.0])
    # the nominal limits exactly, as Ruckig failed on them
    monkeypatch.setattr(
        transitions, "planning_limits", lambda lim, _p: (lim.velocity, lim.acceleration)
    )
    params = TimingParams()
    traj = transitions._leg(Ruckig(1, params.dt), start, goal, limits, params, 0, 0)
    assert np.isfinite(traj.duration) and traj.duration > 0

    class FailsFirst:
        def __init__(self):
            self.ruckig, self.calls = Ruckig(1, params.dt), 0

        def validate_input(self, *args):
            return self.ruckig.validate_input(*args)

        def calculate(self, inp, out):
            self.calls += 1
            if self.calls == 1:
                raise RuckigError("[ruckig] error in step 1, dof: 0")
            return self.ruckig.calculate(inp, out)

    retried = transitions._leg(FailsFirst(), start, goal, limits, params, 0, 0)
    assert retried.duration >= traj.duration
    monkeypatch.setattr(transitions, "RUCKIG_RETRY_SCALES", ())
    with pytest.raises(TimingInfeasible, match="step 1"):
        transitions._leg(FailsFirst(), start, goal, limits, params, 0, 0)


def test_a_leg_stays_on_its_line_where_joint_phase_sync_does_not():
    """The Panda's approach from rest to a working pose: timed as 7 phase-synchronized
    joints, Ruckig fell back to time synchronization (joint 1 was 0.84 of the way where
    joint 0 was 0.73) and the tool swung 4 cm below a surface the straight line clears;
    one parameter along the line keeps every sample on it, within each joint's limits."""
    from planner.robot import load_robot

    panda = load_robot("panda")
    goal = np.array([-0.824, 1.499, 1.772, -1.793, -1.456, 1.394, -2.659])
    lim = Limits(panda.joint_names, panda.velocity, panda.acceleration, panda.jerk)
    (leg,) = time_transition(panda.rest, np.zeros((0, 7)), goal, lim, TimingParams(), 0)
    h = 1e-3
    t, q, qd, qdd, _ = resample([leg], h)[0]
    d = goal - panda.rest
    frac = (q - panda.rest) / d
    np.testing.assert_allclose(frac, frac[:, :1] * np.ones((1, 7)), atol=1e-9)
    assert np.all(np.abs(qd) <= 1.001 * panda.velocity)
    assert np.all(np.abs(qdd) <= 1.001 * panda.acceleration)
    assert np.all(np.abs(np.diff(qdd, axis=0) / h) <= 1.001 * panda.jerk)


def test_collision_hook_names_the_leg_and_the_links_of_a_leg_through_a_table():
    """A table between the rest pose (gripper 1.18 m up) and a working pose (0.77 m): the
    leg between them crosses it, and the sample-by-sample check names the links."""
    from extraction import Surface
    from planner.errors import CollisionUnavoidable
    from planner.ik.collision_scene import CollisionScene
    from planner.robot import load_robot

    robot = load_robot()
    work = np.array([-1.1065, -0.1667, -1.5611, -1.7415, -1.4054, -1.5524, -2.6137])
    table = Surface(size=(0.8, 0.8), origin=(0.2, -0.7, 0.95), yaw=0.0)
    scene = CollisionScene(robot, table, 0.02, 1e-3, self_margin=0.005)
    lim = Limits(robot.joint_names, robot.velocity, robot.acceleration, robot.jerk)
    with pytest.raises(CollisionUnavoidable) as info:
        time_transition(robot.rest, np.zeros((0, 7)), work, lim, TimingParams(), 4, collision=scene)
    exc = info.value
    assert exc.where.startswith("transition 4 leg 0 at t=") and "table" in exc.links
    assert exc.distance < exc.required == pytest.approx(0.02) and exc.index is None
    # Without the table the same leg is clear of the body.
    clear = CollisionScene(robot, None, 0.02, 1e-3, self_margin=0.005)
    legs = time_transition(
        robot.rest, np.zeros((0, 7)), work, lim, TimingParams(), 4, collision=clear
    )
    assert len(legs) == 1


def test_leg_samples_equal_ruckig_at_time_per_sample():
    # the vector evaluation maps Ruckig's own 1-DoF states: bit for bit what at_time gives
    from ruckig import Ruckig

    from planner.timing.transitions import _leg, _sampler

    params = TimingParams()
    traj = _leg(Ruckig(1, params.dt), START, GOAL, limits(), params, 0, 0)
    evaluate = _sampler(traj, 7, traj.duration)
    t = np.concatenate([np.linspace(-0.1, traj.duration + 0.1, 777), [traj.duration]])
    q, qd, qdd, contact = evaluate(t)
    for i, ti in enumerate(np.clip(t, 0.0, traj.duration)):
        p, v, a = traj.at_time(float(ti))
        assert np.array_equal(q[i], p) and np.array_equal(qd[i], v) and np.array_equal(qdd[i], a)
    assert not contact.any() and evaluate(np.zeros(0))[0].shape == (0, 7)
