"""Jerk-limited transitions (lifts, transfers, approach, return) with Ruckig 0.19.

A transition from a rest state through via points to a rest state is a chain of
single state-to-state Ruckig motions, each from rest to rest (intermediate
waypoints are a Ruckig pro feature). Every leg is

* straight in joint space by construction: one Ruckig motion of the path parameter
  ``s`` from 0 to ``D = max |b - a|`` [rad], with ``q(t) = a + s(t) (b - a) / D`` and
  the parameter's limits the tightest joint's (``v_s = min_i v_i D / |b_i - a_i|``, the
  same for acceleration and jerk), so every joint keeps its own limits. Ruckig's
  ``Synchronization.Phase`` on the n joints gives the same line only when it can: on a
  Panda approach from rest it fell back to time synchronization, and the leg swung
  4 cm below the surface off the line that the planner's clearance rounds and detours
  had judged clear. The line's timing is the phase-synchronized one where that exists;
* ``DurationDiscretization.Discrete`` with ``delta_time = dt``: Ruckig itself makes
  the duration a multiple of the output period, so legs end on the sample grid;
* Ruckig's ``validate_input`` on the n joints' input before ``calculate``; its errors
  and non-success ``Result`` codes become :class:`~planner.errors.TimingInfeasible`.

Each leg is then resampled at ``proof_period`` and checked against the velocity
and acceleration limits, as the strokes are.

Surface clearance: the caller may pass ``min_height(angles (K, n)) -> (K,)``, the
signed height [m] of the tool's lowest point above the surface computed by forward
kinematics. If any resampled state is lower than ``-height_tolerance``, the
transition raises ``TimingInfeasible`` naming the leg, time and depth; the caller
then adds a higher via point. (We do not invent via points here: "higher" needs
the kinematics, which the caller owns.)

Collision: the caller may pass a :class:`CollisionHook` (the planner's collision scene:
the arm's hulls vs the table and the robot's other links). Every leg is evaluated at the
plan's sample times (every ``dt``, the samples a plan file holds and the check replays);
a sample where a pair is more than the hook's ``tolerance`` inside its required distance
raises :class:`~planner.errors.CollisionUnavoidable` naming the transition, the leg, the
time and the two links. The caller raises via points first; this is the proof.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

import numpy as np
from ruckig import (
    DurationDiscretization,
    InputParameter,
    Result,
    Ruckig,
    RuckigError,
    Trajectory,
)

from ..errors import CollisionUnavoidable, InvalidConfig, TimingInfeasible
from .inputs import Limits, TimingParams, planning_limits
from .segment import TimedSegment, dense_times, limit_ratios

MinHeight = Callable[[np.ndarray], np.ndarray]
"""angles (K, n) [rad] -> signed height of the tool above the surface (K,) [m]."""


class CollisionHook(Protocol):
    """Clearances of joint configurations in a collision scene.

    Attributes:
        tolerance: a slack down to ``-tolerance`` is accepted [m].
    """

    tolerance: float

    def angle_clearances(self, angles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """angles (K, n) [rad] -> (slack distance - required (K,) [m], pair index (K,))."""
        ...

    def describe(self, pair: int) -> tuple[tuple[str, str], float]:
        """(the pair's two link names, its required distance [m])."""
        ...


RUCKIG_SUCCESS = (Result.Working, Result.Finished)
"""Result codes of a successful offline ``calculate`` (Working: a trajectory was computed)."""

DISCRETE_DURATION_TOL = 1e-6
"""Ruckig's discrete durations are multiples of dt up to this many periods (float noise)."""


#: Limit scales tried after Ruckig's solver fails on valid input [-]. Ruckig 0.19 raised
#: "error in step 1" on a plain rest-to-rest PR2 leg that it solved with limits 0.1 %
#: lower: a numerical corner of its solver, not an infeasible motion. Lower limits stay
#: within the robot's, so a retry only costs a little time.
RUCKIG_RETRY_SCALES = (0.999, 0.99)


class LineTrajectory:
    """A rest-to-rest motion along the joint-space segment a -> b: the 1-DoF Ruckig
    trajectory ``line`` of the parameter s in [0, D] [rad] mapped to the joints.

    Attributes:
        duration: the motion's duration [s].
    """

    def __init__(self, line: Trajectory, start: np.ndarray, direction: np.ndarray) -> None:
        self.line = line
        self.duration = float(line.duration)
        self.start = start
        self.direction = direction  # (b - a) / D, largest |component| 1

    def at_time(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(positions, velocities, accelerations), each (n,), at time t [s]."""
        p, v, a = self.line.at_time(t)
        u = self.direction
        return self.start + p[0] * u, v[0] * u, a[0] * u


def _leg(
    ruckig: Ruckig,
    start: np.ndarray,
    goal: np.ndarray,
    limits: Limits,
    params: TimingParams,
    segment: int,
    leg: int,
) -> LineTrajectory:
    """One rest-to-rest motion from ``start`` to ``goal`` (n,) [rad] along the straight
    joint-space segment between them (see the module docstring). ``ruckig`` is a 1-DoF
    Ruckig at ``params.dt``.

    The planning limits (:func:`~planner.timing.inputs.planning_limits`) and the nominal
    jerk limits are validated for the n joints by Ruckig, then turned into the path
    parameter's.
    """
    vel, acc = planning_limits(limits, params)
    jerk = np.asarray(limits.jerk, dtype=float)
    n = limits.dof
    joints = InputParameter(n)
    joints.current_position = start.tolist()
    joints.current_velocity = [0.0] * n
    joints.current_acceleration = [0.0] * n
    joints.target_position = goal.tolist()
    joints.target_velocity = [0.0] * n
    joints.target_acceleration = [0.0] * n
    joints.max_velocity = vel.tolist()
    joints.max_acceleration = acc.tolist()
    joints.max_jerk = jerk.tolist()
    try:
        Ruckig(n).validate_input(joints, False, True)
    except RuckigError as exc:
        msg = " ".join(str(exc).split())
        raise TimingInfeasible(segment, f"transition leg {leg}: ruckig: {msg}") from None
    delta = np.asarray(goal, dtype=float) - np.asarray(start, dtype=float)
    length = float(np.max(np.abs(delta)))
    u = delta / length
    moving = np.abs(u) > 0.0
    scale = 1.0 / np.abs(u[moving])
    line_limits = [float(np.min(lim[moving] * scale)) for lim in (vel, acc, jerk)]
    inp = InputParameter(1)
    inp.current_position = [0.0]
    inp.current_velocity = [0.0]
    inp.current_acceleration = [0.0]
    inp.target_position = [length]
    inp.target_velocity = [0.0]
    inp.target_acceleration = [0.0]
    inp.duration_discretization = DurationDiscretization.Discrete
    traj = Trajectory(1)
    failure = ""
    for factor in (1.0, *RUCKIG_RETRY_SCALES):
        inp.max_velocity = [factor * line_limits[0]]
        inp.max_acceleration = [factor * line_limits[1]]
        inp.max_jerk = [factor * line_limits[2]]
        try:
            ruckig.validate_input(inp, False, True)
            result = ruckig.calculate(inp, traj)
        except RuckigError as exc:
            failure = "ruckig: " + " ".join(str(exc).split())
            continue
        if result in RUCKIG_SUCCESS:
            return LineTrajectory(traj, np.asarray(start, dtype=float), u)
        failure = f"ruckig {result}"
    raise TimingInfeasible(segment, f"transition leg {leg}: {failure}")


def _sampler(traj: LineTrajectory, n: int, duration: float):
    """Vector evaluation of a leg at times t (K,) [s]: the path parameter's state from
    Ruckig's ``at_time`` at each time, mapped to the joints in one pass (the same values
    as :meth:`LineTrajectory.at_time` per sample)."""
    line, start, u = traj.line, traj.start, traj.direction

    def evaluate(t: np.ndarray):
        t = np.clip(np.asarray(t, dtype=float), 0.0, duration)
        if t.size == 0:
            empty = np.empty((0, n))
            return empty, empty.copy(), empty.copy(), np.zeros(0, dtype=bool)
        # (K, 3, 1): position, velocity, acceleration of the 1-DoF parameter
        state = np.array([line.at_time(ti) for ti in t.tolist()], dtype=float)
        s, sd, sdd = state[:, 0, :], state[:, 1, :], state[:, 2, :]
        return start + s * u, sd * u, sdd * u, np.zeros(t.shape[0], dtype=bool)

    return evaluate


def time_transition(
    start: np.ndarray,
    via: np.ndarray,
    goal: np.ndarray,
    limits: Limits,
    params: TimingParams,
    segment: int,
    min_height: MinHeight | None = None,
    collision: CollisionHook | None = None,
) -> tuple[TimedSegment, ...]:
    """Time a rest-to-rest transition start -> via[0] -> ... -> goal as chained Ruckig legs.

    Args:
        start, goal: joint positions, shape (n,) [rad].
        via: via points, shape (M, n) [rad], M >= 0.
        limits: velocity, acceleration and jerk limits.
        params: timing parameters (dt, check_period, limit_tolerance, duplicate_tol,
            height_tolerance).
        segment: the transition's index in the plan sequence (for errors).
        min_height: optional clearance hook (see the module docstring).
        collision: optional collision hook (see the module docstring).

    Returns:
        One TimedSegment per leg (legs shorter than ``duplicate_tol`` are dropped).

    Raises:
        TimingInfeasible: Ruckig rejects the input or fails, a leg breaks a limit in
            the dense check, or the tool dips below the surface.
        CollisionUnavoidable: a sample of a leg is inside a pair's required distance.
    """
    n = limits.dof
    pts = np.vstack(
        [np.reshape(start, (1, -1)), np.reshape(via, (-1, n)), np.reshape(goal, (1, -1))]
    )
    if pts.shape[1] != n:
        raise InvalidConfig(f"waypoints have {pts.shape[1]} joints, limits {n}", field="transition")
    ruckig = Ruckig(1, params.dt)
    legs: list[TimedSegment] = []
    for j in range(pts.shape[0] - 1):
        a, b = pts[j], pts[j + 1]
        if np.max(np.abs(b - a)) <= params.duplicate_tol:
            continue
        traj = _leg(ruckig, a, b, limits, params, segment, j)
        steps = int(round(traj.duration / params.dt))
        if steps < 1 or abs(traj.duration - steps * params.dt) > DISCRETE_DURATION_TOL * params.dt:
            raise TimingInfeasible(
                segment, f"transition leg {j}: duration {traj.duration} s is not a multiple of dt"
            )
        evaluate = _sampler(traj, n, traj.duration)
        t = dense_times(steps * params.dt, params.proof_period, segment=segment)
        q, qd, qdd, _ = evaluate(t)
        ratios = limit_ratios(t, qd, qdd, *planning_limits(limits, params))
        if not ratios.within(params.limit_tolerance):
            raise TimingInfeasible(
                segment,
                f"transition leg {j}: ruckig output exceeds limits (velocity ratio "
                f"{ratios.velocity:.4f}, acceleration ratio {ratios.acceleration:.4f})",
            )
        if min_height is not None:
            h = np.asarray(min_height(q), dtype=float).reshape(-1)
            if h.shape != t.shape:
                raise InvalidConfig(
                    f"min_height returned shape {h.shape}, want {t.shape}", field="min_height"
                )
            i = int(np.argmin(h))
            if h[i] < -params.height_tolerance:
                raise TimingInfeasible(
                    segment,
                    f"transition leg {j} dips {-h[i]:.4f} m below the surface at t={t[i]:.3f} s "
                    f"(q={np.round(q[i], 4).tolist()}); add a higher via point",
                )
        if collision is not None:
            _check_collision(collision, evaluate, steps, params.dt, segment, j)
        legs.append(TimedSegment("transition", segment, steps, params.dt, evaluate))
    return tuple(legs)


def _check_collision(
    hook: CollisionHook, evaluate, steps: int, dt: float, segment: int, leg: int
) -> None:
    """Raise CollisionUnavoidable when a sample of the leg (every dt) is too close."""
    t = np.arange(steps + 1) * dt
    q = evaluate(t)[0]
    slack, pair = hook.angle_clearances(q)
    i = int(np.argmin(slack))
    if slack[i] < -hook.tolerance:
        links, required = hook.describe(int(pair[i]))
        raise CollisionUnavoidable(
            f"transition {segment} leg {leg} at t={t[i]:.2f} s",
            links,
            float(slack[i]) + required,
            required,
            detail="no via point found that clears it (move the base or the surface)",
        )
