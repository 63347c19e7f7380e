"""Time-optimal timing of contact strokes with TOPP-RA (toppra 0.6).

Method, per stroke:

1. Waypoints closer than ``duplicate_tol`` are merged. The stroke is cut where
   consecutive joint-space chords turn by more than ``corner_angle`` (corners of
   zigzags, cusps of loops and reversals): each piece starts and ends at rest, so
   no spline is asked to turn through a corner (it would overshoot geometrically,
   and TOPP-RA would overshoot the limits around it).
2. A piece's geometric path is ``p(u) = [q(u), sigma(u)]``, a
   ``toppra.SplineInterpolator`` (cubic, not-a-knot) over the joint-space chord
   length ``u`` [rad]. ``sigma`` [m] is the contact point's arc length, increasing
   only between contact waypoints. The cleaning-speed cap is then toppra's own
   ``JointVelocityConstraint`` on the ``sigma`` dimension (limit ``v_max``), next
   to the joint velocity limits; ``JointAccelerationConstraint`` (interpolation
   discretization) carries the joint acceleration limits and
   ``arc_acceleration_bound`` on ``sigma``.
3. ``toppra.algorithm.TOPPRA`` on a grid of ``grid_subdivisions`` points per
   waypoint interval, seidel solver, ``parametrizer="ParametrizeConstAccel"``,
   from rest to rest. Its duration ``T`` is the piece's optimum.
4. ``T`` is rounded up to ``n * dt`` by slowing the piece uniformly by
   ``k = T / (n dt) <= 1``: ``q(t) = P(k t)``, ``qd = k P'``, ``qdd = k^2 P''``, which
   only lowers velocities and accelerations and puts the piece's end on the grid.
5. Proof: the final piece is resampled at ``check_period`` plus every grid point's
   time; every ``|qd| <= (1 + limit_tolerance) vmax``, ``|qdd| <= (1 + tol) amax``
   and contact speed ``<= (1 + tol) v_max`` must hold. If not, the piece is
   re-timed with proportionally scaled limits (at most ``max_retimes`` times); a
   piece that still fails raises :class:`~planner.errors.TimingInfeasible`.

toppra 0.6 has no jerk constraint: stroke accelerations are piecewise continuous.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import toppra
import toppra.algorithm
import toppra.constraint

from ..errors import InvalidConfig, TimingInfeasible
from .inputs import Limits, StrokeInput, TimingParams
from .segment import TimedSegment, dense_times, limit_ratios, steps_for


@dataclass(frozen=True)
class StrokeTiming:
    """A timed stroke.

    Attributes:
        pieces: the rest-to-rest pieces, in order.
        start: first joint position, shape (n,) [rad].
        end: last joint position, shape (n,) [rad].
        report: optimum, executed and lower-bound durations [s], corners, re-timings.
    """

    pieces: tuple[TimedSegment, ...]
    start: np.ndarray
    end: np.ndarray
    report: dict[str, Any]


def distinct_waypoints(q: np.ndarray, tol: float) -> np.ndarray:
    """Indices of waypoints (N, n) kept after merging runs closer than ``tol`` (max-abs) [rad].

    The first and last waypoints are always kept.
    """
    keep = [0]
    for i in range(1, q.shape[0]):
        if np.max(np.abs(q[i] - q[keep[-1]])) > tol:
            keep.append(i)
    if keep[-1] != q.shape[0] - 1:
        if len(keep) > 1:
            keep[-1] = q.shape[0] - 1
        else:
            keep.append(q.shape[0] - 1)
    return np.asarray(keep, dtype=int)


def corner_indices(q: np.ndarray, angle: float) -> np.ndarray:
    """Interior waypoints of ``q`` (m, n) where the joint-space chord turns by > angle [rad]."""
    d = np.diff(q, axis=0)
    if d.shape[0] < 2:
        return np.zeros(0, dtype=int)
    nrm = np.linalg.norm(d, axis=1)
    cos = np.sum(d[:-1] * d[1:], axis=1) / (nrm[:-1] * nrm[1:])
    return 1 + np.flatnonzero(np.arccos(np.clip(cos, -1.0, 1.0)) > angle)


def _solve(path, grid, vlim, alim, segment: int, piece: int):
    """One TOPP-RA solve from rest to rest; TimingInfeasible with toppra's status on failure."""
    try:
        constraints = [
            toppra.constraint.JointVelocityConstraint(vlim),
            toppra.constraint.JointAccelerationConstraint(alim),
        ]
        algo = toppra.algorithm.TOPPRA(
            constraints,
            path,
            gridpoints=grid,
            solver_wrapper="seidel",
            parametrizer="ParametrizeConstAccel",
        )
    except ValueError as exc:  # toppra's own validation of limits and grid
        raise TimingInfeasible(
            segment, f"stroke piece {piece}: toppra rejected input: {exc}"
        ) from None
    traj = algo.compute_trajectory(0.0, 0.0)
    code = algo.problem_data.return_code
    if traj is None or code != toppra.algorithm.ParameterizationReturnCode.Ok:
        raise TimingInfeasible(segment, f"stroke piece {piece}: toppra {code}")
    return traj, algo.problem_data


def _time_piece(
    q: np.ndarray,
    sigma: np.ndarray,
    contact: np.ndarray,
    limits: Limits,
    v_max: float,
    params: TimingParams,
    segment: int,
    piece: int,
) -> tuple[TimedSegment, dict[str, Any]]:
    """Time one rest-to-rest piece: q (m, n) [rad], sigma (m,) [m], contact (m,)."""
    n = limits.dof
    du = np.linalg.norm(np.diff(q, axis=0), axis=1)
    u = np.concatenate([[0.0], np.cumsum(du)])
    g = int(params.grid_subdivisions)
    frac = np.arange(g) / g
    grid = np.concatenate([(u[:-1, None] + du[:, None] * frac[None, :]).ravel(), [u[-1]]])
    path = toppra.SplineInterpolator(u, np.column_stack([q, sigma]))
    interval_contact = contact[:-1] & contact[1:]
    vmax_full = np.append(limits.velocity, v_max)
    amax_check = np.append(limits.acceleration, np.inf)  # sigma's acceleration is not limited
    scale_v = scale_a = 1.0
    optimum = float("nan")
    for attempt in range(int(params.max_retimes) + 1):
        vlim = vmax_full * scale_v
        alim = np.append(limits.acceleration * scale_a, params.arc_acceleration_bound)
        traj, data = _solve(path, grid, vlim, alim, segment, piece)
        duration = float(traj.duration)
        if attempt == 0:
            optimum = duration
        steps = steps_for(duration, params.dt)
        k = duration / (steps * params.dt)
        # Grid times of the constant-acceleration parametrization (toppra's definition).
        gp, sd = data.gridpoints, data.sd_vec
        t_grid = np.concatenate([[0.0], np.cumsum(2.0 * np.diff(gp) / (sd[:-1] + sd[1:]))])
        mid = 0.5 * (gp[:-1] + gp[1:])
        w = np.clip(np.searchsorted(u, mid, side="right") - 1, 0, len(u) - 2)
        grid_contact = interval_contact[w]

        def full(t: np.ndarray, traj=traj, k=k, duration=duration):
            tau = np.clip(np.asarray(t, dtype=float) * k, 0.0, duration)
            return tau, traj(tau), traj(tau, 1) * k, traj(tau, 2) * (k * k)

        t_check = dense_times(steps * params.dt, params.check_period, t_grid / k)
        _, _, pd, pdd = full(t_check)
        ratios = limit_ratios(t_check, pd, pdd, vmax_full, amax_check)
        if ratios.within(params.limit_tolerance):

            def evaluate(t: np.ndarray, full=full, t_grid=t_grid, grid_contact=grid_contact):
                tau, p, pd, pdd = full(t)
                j = np.clip(
                    np.searchsorted(t_grid, tau, side="right") - 1, 0, len(grid_contact) - 1
                )
                return p[:, :n], pd[:, :n], pdd[:, :n], grid_contact[j]

            seg = TimedSegment("stroke", segment, steps, params.dt, evaluate)
            info = {
                "optimum": optimum,
                "executed": seg.duration,
                "retimes": attempt,
                "limit_scale": [scale_v, scale_a],
                "grid_points": int(len(grid)),
                "velocity_ratio": ratios.velocity,
                "acceleration_ratio": ratios.acceleration,
            }
            return seg, info
        tol = 1.0 + params.limit_tolerance
        if ratios.velocity > tol:
            scale_v *= min(params.retime_shrink, 1.0 / ratios.velocity)
        if ratios.acceleration > tol:
            scale_a *= min(params.retime_shrink, 1.0 / ratios.acceleration)
    names = list(limits.joint_names) + ["contact_speed"]
    raise TimingInfeasible(
        segment,
        f"stroke piece {piece}: limits still exceeded after {params.max_retimes} re-timings "
        f"(velocity ratio {ratios.velocity:.4f} on {names[ratios.velocity_joint]}, "
        f"acceleration ratio {ratios.acceleration:.4f} on {names[ratios.acceleration_joint]})",
    )


def time_stroke(
    stroke: StrokeInput, limits: Limits, v_max: float, params: TimingParams, segment: int
) -> StrokeTiming:
    """Time one stroke with TOPP-RA (see the module docstring).

    Args:
        stroke: the joint path, angles (N, n) [rad], arc length (N,) [m], contact (N,).
        limits: joint limits, n joints.
        v_max: cleaning-speed cap of the contact point along the surface [m/s].
        params: timing parameters.
        segment: the stroke's index in the plan sequence (for errors).

    Raises:
        TimingInfeasible: toppra fails (with its status) or the dense proof keeps failing.
        InvalidConfig: the stroke's joint count differs from the limits'.
    """
    if stroke.angles.shape[1] != limits.dof:
        raise InvalidConfig(
            f"has {stroke.angles.shape[1]} joints, limits have {limits.dof}", field="stroke.angles"
        )
    q_all = stroke.angles
    keep = distinct_waypoints(q_all, params.duplicate_tol)
    both = stroke.contact[:-1] & stroke.contact[1:]
    sigma_all = np.concatenate([[0.0], np.cumsum(np.where(both, np.diff(stroke.arc_length), 0.0))])
    q, sigma, contact = q_all[keep], sigma_all[keep], stroke.contact[keep]
    moving = np.max(np.abs(q[-1] - q[0])) > params.duplicate_tol or len(keep) > 2
    corners = corner_indices(q, params.corner_angle) if moving else np.zeros(0, dtype=int)
    bounds = [0, *corners.tolist(), len(q) - 1] if moving else []
    pieces, infos = [], []
    for j, (a, b) in enumerate(zip(bounds[:-1], bounds[1:], strict=True)):
        seg, info = _time_piece(
            q[a : b + 1], sigma[a : b + 1], contact[a : b + 1], limits, v_max, params, segment, j
        )
        pieces.append(seg)
        infos.append(info)
    length = stroke.contact_length
    optimum = float(sum(i["optimum"] for i in infos))
    executed = float(sum(p.duration for p in pieces))
    report = {
        "waypoints": int(q_all.shape[0]),
        "pieces": len(pieces),
        "corners": [int(keep[c]) for c in corners],
        "contact_length": length,
        "lower_bound": length / v_max,
        "optimum": optimum,
        "executed": executed,
        "executed_over_optimum": executed / optimum if optimum > 0 else 1.0,
        "retimes": int(sum(i["retimes"] for i in infos)),
        "grid_points": int(sum(i["grid_points"] for i in infos)),
        "velocity_ratio": max((i["velocity_ratio"] for i in infos), default=0.0),
        "acceleration_ratio": max((i["acceleration_ratio"] for i in infos), default=0.0),
    }
    return StrokeTiming(tuple(pieces), q_all[0].copy(), q_all[-1].copy(), report)
