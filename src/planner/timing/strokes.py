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
3. ``toppra.algorithm.TOPPRA`` on a grid of at least ``grid_subdivisions`` points per
   waypoint interval and intervals no longer than ``grid_step`` (:func:`path_grid`),
   seidel solver, ``parametrizer="ParametrizeConstAccel"``, from rest to rest (its two
   passes run by :func:`~.reachability.time_optimal`: toppra's algorithm on toppra's
   solver wrapper, bit for bit, without its per-stage Python overhead). Its
   duration ``T`` without the jerk cap below is the piece's optimum (reported as
   ``optimum``; with the cap, ``capped_optimum``). The limits handed to toppra are
   :func:`~planner.timing.inputs.planning_limits` (nominal, less the proof tolerance
   and the interpolation margin). With ``stroke_jerk``, where the waypoints turn
   sharply, :func:`~.caps.jerk_speed_cap` adds a path-speed cap on an extra identity dimension
   (``JointVelocityConstraintVarying``), so that the path's own ``q3(u) sd^3`` jerk
   (q3: third derivative) stays within ``geometric_jerk_share`` of the jerk limit.
4. Continuous acceleration: toppra's constant-acceleration profile jumps in
   acceleration. The path-velocity profile is box-filtered over a window ``W``
   (:mod:`.profile`): ``ramp_factor * max_j(a_j / J_j)`` with ``stroke_jerk`` (the
   default), else ``ramp_window``. Exactly the same path, at rest with zero acceleration at both
   ends, continuous acceleration, path jerk ``<= jump(sdd) / W``; with
   ``W = max(a / J)`` a trapezoid becomes the double-S profile at the jerk limit. The
   duration grows by ``W``. ``q = P(s)``, ``qd = P1 sd``, ``qdd = P2 sd^2 + P1 sdd``,
   ``qddd = P3 sd^3 + 3 P2 sd sdd + P1 sddd`` (Pk: k-th derivative) are evaluated
   exactly from the spline and the filtered profile.
5. The duration is rounded up to ``n * dt`` by slowing the piece uniformly by
   ``k <= 1`` (``q(t) = P(s(k t))``: velocities scale by k, accelerations by k^2,
   jerks by k^3), which puts the piece's end on the grid.
6. Proof: the piece is resampled at ``proof_period`` (``check_period``, or ``dt`` if shorter) plus every kink of the filtered
   profile; ``|qd|``, ``|qdd|`` and the contact speed must be within the planning
   limits, times ``1 + limit_tolerance`` (without ``stroke_jerk`` the acceleration
   limit keeps the interpolation margin for the piece's own jerk,
   :func:`~.caps.interpolation_limits`), and with ``stroke_jerk`` ``|qddd|`` within the jerk
   limits. The jerk is reported either way. If the proof fails, first (at most
   ``local_resolves`` times) the piece is solved again with its path speed capped
   where the acceleration overshot (:func:`~.caps.local_speed_cap`); then it is re-timed
   without a new solve: its window is widened when that is cheaper in time (the filter's
   jerk ~ 1 / W), else it is slowed. With ``stroke_jerk`` the first ``WARP_PASSES``
   slow-downs are local: the piece's clock is slowed only around the samples over a limit
   (:mod:`.warp`, reported as ``warp``, the seconds it adds); the rest (at least the last
   ``UNIFORM_RESERVE``) slow it uniformly by ``k`` (from the velocity, acceleration or jerk
   ratio). At most ``max_retimes`` attempts in all, then
   :class:`~planner.errors.TimingInfeasible`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import toppra
import toppra.algorithm
import toppra.constraint

from ..errors import InvalidConfig, TimingInfeasible
from .caps import interpolation_limits, jerk_speed_cap, local_speed_cap
from .corners import corner_indices, distinct_waypoints
from .geometry import SplineDerivatives, box_constraints
from .inputs import Limits, StrokeInput, TimingParams, planning_limits
from .profile import BoxFilteredProfile
from .reachability import time_optimal
from .segment import TimedSegment, dense_times, limit_ratios, steps_for
from .warp import WARP_STEP, ClockWarp, slowdown_need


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


def path_grid(u: np.ndarray, subdivisions: int, step: float) -> np.ndarray:
    """TOPP-RA grid over knots ``u`` (m,) [rad]: every knot interval split into
    ``max(subdivisions, ceil(length / step))`` equal parts, shape (G,)."""
    du = np.diff(u)
    parts = np.maximum(int(subdivisions), np.ceil(du / step - 1e-9).astype(int))
    start = np.repeat(u[:-1], parts)
    length = np.repeat(du / parts, parts)
    index = np.arange(parts.sum()) - np.repeat(np.cumsum(parts) - parts, parts)
    return np.append(start + index * length, u[-1])


def _solve(path, grid, vlim, alim, segment: int, piece: int, cap=None):
    """One TOPP-RA solve from rest to rest: its duration [s] and toppra's problem data
    (``gridpoints``, ``sd_vec``); TimingInfeasible with toppra's status on failure.

    ``cap``: path-speed cap at each grid point (G,) [1/s] for the last path dimension
    (the identity u -> u), or None when that dimension is absent.
    """
    try:
        velocity, acceleration = box_constraints(vlim, alim)
        if cap is not None:
            upper = np.column_stack([np.broadcast_to(vlim, (len(grid), len(vlim))), cap])
            table = dict(zip(grid.tolist(), np.stack([-upper, upper], axis=2), strict=True))
            velocity = toppra.constraint.JointVelocityConstraintVarying(table.__getitem__)
        constraints = [velocity, acceleration]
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
    with np.errstate(divide="ignore"):  # a zero speed somewhere is reported below
        data = time_optimal(algo, 0.0, 0.0)
    code = data.return_code
    if code != toppra.algorithm.ParameterizationReturnCode.Ok or data.sd_vec is None:
        raise TimingInfeasible(segment, f"stroke piece {piece}: toppra {code}")
    # the duration of toppra's constant-acceleration parametrization of the profile (what
    # compute_trajectory's ParametrizeConstAccel would build, without building it)
    sd = np.maximum(np.asarray(data.sd_vec, dtype=float), 0.0)
    with np.errstate(divide="ignore"):
        duration = float(np.sum(2.0 * np.diff(data.gridpoints) / (sd[:-1] + sd[1:])))
    return duration, data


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
    grid = path_grid(u, int(params.grid_subdivisions), params.grid_step)
    path = toppra.SplineInterpolator(u, np.column_stack([q, sigma]))
    spline = path.cspl  # scipy CubicSpline: derivatives of any order, exactly
    derivatives = SplineDerivatives.of(spline)
    cap = jerk_speed_cap(spline, grid, limits, params, v_max) if params.stroke_jerk else None
    interval_contact = contact[:-1] & contact[1:]
    vel, acc = planning_limits(limits, params)
    vmax_full = np.append(vel, v_max / (1.0 + params.limit_tolerance))
    capped: list = []  # the path with the identity dimension u, built when first needed

    def solve(cap):
        # the identity dimension u carries the path-speed cap, when there is one
        extra = 1 if cap is None else 2
        alim = np.append(acc, [params.arc_acceleration_bound] * extra)
        if cap is not None and not capped:
            capped.append(toppra.SplineInterpolator(u, np.column_stack([q, sigma, u])))
        geometric = path if cap is None else capped[0]
        return _solve(geometric, grid, vmax_full, alim, segment, piece, cap)

    capped_optimum, data = solve(cap)
    # The optimum is TOPP-RA's without any jerk consideration (velocity, acceleration,
    # cleaning speed): what the executed duration is measured against either way.
    optimum = capped_optimum if cap is None else solve(None)[0]
    resolves = 0
    amax_check = np.append(acc, np.inf)  # sigma's acceleration is not limited
    jmax_check = np.append(limits.jerk, np.inf)
    # Without ``stroke_jerk`` the jerk is measured for the report but not enforced.
    jerk_tol = params.limit_tolerance if params.stroke_jerk else np.inf
    width = ramp_width(limits, params, segment)
    slow = 1.0  # uniform time scaling: the piece runs at P(slow * t), slow <= 1
    widened = False  # whether the last re-timing widened the window
    warp = ClockWarp.identity()  # local slow-downs (jerk-limited strokes only)
    warps = 0
    for attempt in range(int(params.max_retimes) + 1):
        profile = BoxFilteredProfile.from_grid(data.gridpoints, data.sd_vec, width, segment)
        if warp.empty:
            warp = ClockWarp.identity(profile.duration, WARP_STEP)
        warped = float(warp.forward(np.array([profile.duration]))[0])
        steps = steps_for(warped / slow, params.dt)
        k = warped / (steps * params.dt)  # <= slow: the end falls on the dt grid

        def full(t: np.ndarray, profile=profile, k=k, warp=warp, position=True):
            # position=False: the proof's evaluation, without the joint positions (None)
            tau, (kk, k1, k2) = warp.inverse_and_rates(np.asarray(t, dtype=float) * k, segment)
            s, s1, s2, s3 = profile(tau)
            sd = (s1 * kk)[:, None] * k
            sdd = (s2 * kk**2 + s1 * k1)[:, None] * k**2
            sddd = (s3 * kk**3 + 3.0 * s2 * kk * k1 + s1 * k2)[:, None] * k**3
            p0, p1, p2, p3 = derivatives(s, position)
            ramp = p1 * sddd  # the filter's (and the warp's) part of the jerk
            pddd = p3 * sd**3 + 3.0 * p2 * sd * sdd + ramp
            return s, p0, p1 * sd, p2 * sd**2 + p1 * sdd, pddd, ramp, tau

        kinks = warp.forward(np.concatenate([profile.kinks(), warp.edges()])) / k
        t_check = dense_times(steps * params.dt, params.proof_period, kinks, segment)
        s_check, _, pd, pdd, pddd, ramp, tau_check = full(t_check, position=False)
        amax_t = amax_check
        if not params.stroke_jerk:
            amax_t = interpolation_limits(t_check, pddd[:, :n], limits, params)
        ratios = limit_ratios(t_check, pd, pdd, vmax_full, amax_t, pddd, jmax_check)
        if ratios.within(params.limit_tolerance, jerk_tol):

            def evaluate(t: np.ndarray, full=full):
                s, p, pd, pdd, _, _, _ = full(t)
                j = np.clip(np.searchsorted(u, s, side="right") - 1, 0, len(interval_contact) - 1)
                return p[:, :n], pd[:, :n], pdd[:, :n], interval_contact[j]

            seg = TimedSegment("stroke", segment, steps, params.dt, evaluate)
            info = {
                "optimum": optimum,
                "capped_optimum": capped_optimum,
                "executed": seg.duration,
                "ramp": profile.width,
                "retimes": attempt,
                "resolves": resolves,
                "time_scale": k,
                "warp": warped - profile.duration,
                "grid_points": int(len(grid)),
                "velocity_ratio": ratios.velocity,
                "acceleration_ratio": ratios.acceleration,
                "jerk_ratio": ratios.jerk,
            }
            return seg, info
        tol = 1.0 + params.limit_tolerance
        if ratios.acceleration > params.resolve_ratio and resolves < params.local_resolves:
            # Local: cap the path speed where the acceleration overshoots, solve again.
            local = local_speed_cap(s_check, pdd, amax_t, data, tol, params.retime_shrink)
            cap = local if cap is None else np.minimum(cap, local)
            _, data = solve(cap)
            resolves += 1
            slow, widened, warp = 1.0, False, ClockWarp.identity()
            continue
        # Re-timing without a new solve: velocity ~ k, acceleration ~ k^2, jerk ~ k^3 and
        # the filter's jerk ~ 1 / window.
        factor = 1.0
        if ratios.velocity > tol:
            factor = min(factor, 1.0 / ratios.velocity)
        if ratios.acceleration > tol:
            factor = min(factor, ratios.acceleration**-0.5)
        if ratios.jerk > 1.0 + jerk_tol:
            # Widening lowers the filter's jerk ~ 1 / window (and, near a rest, the path
            # acceleration in the curvature terms); slowing lowers every term ~ k^3.
            # Take the cheaper in time.
            model = _widening(ramp, pddd, t_check, ratios, limits.jerk) or ratios.jerk
            widen = min(model, ratios.jerk)
            slower = ratios.jerk ** (-1.0 / 3.0)
            # A widening that did not suffice is not repeated, and the last re-timings
            # (UNIFORM_RESERVE) only slow down: a widening reshapes the ramps and may move
            # the worst jerk elsewhere, higher, while slowing always lowers it (~ k^3).
            cheaper = (widen - 1.0) * width <= (1.0 / slower - 1.0) * steps * params.dt
            reserve = attempt + UNIFORM_RESERVE >= params.max_retimes
            widened = cheaper and not widened and not reserve
            if widened:
                width *= max(1.0 / params.retime_shrink, widen)
            else:
                factor = min(factor, slower)
        else:
            widened = False
        local = warps < WARP_PASSES and attempt + UNIFORM_RESERVE < params.max_retimes
        if factor < 1.0 and params.stroke_jerk and local and not widened:
            # Local: slow the clock only where a limit is exceeded (:mod:`.warp`).
            need = slowdown_need(
                pd, pdd, pddd, vmax_full, amax_t, jmax_check, params.limit_tolerance
            )
            warp = warp.raised(tau_check, need, params.retime_shrink)
            warps += 1
        elif factor < 1.0:
            slow = k * min(params.retime_shrink, factor)
    names = list(limits.joint_names) + ["contact_speed"]
    raise TimingInfeasible(
        segment,
        f"stroke piece {piece}: limits still exceeded after {params.max_retimes} re-timings "
        f"(velocity ratio {ratios.velocity:.4f} on {names[ratios.velocity_joint]}, "
        f"acceleration ratio {ratios.acceleration:.4f} on {names[ratios.acceleration_joint]}, "
        f"jerk ratio {ratios.jerk:.4f} on {names[ratios.jerk_joint]})",
    )


WARP_PASSES = 2
"""At most this many re-timings of a jerk-limited piece slow its clock locally
(:meth:`~.warp.ClockWarp.raised`) instead of uniformly [-]: each costs one more proof, and
the bumps' own derivatives may leave a small excess for the next one. 2: on the sponge,
scrubber and dense sponge samples a third one never changed a duration."""

UNIFORM_RESERVE = 3
"""The last this many of ``max_retimes`` are uniform slow-downs, which always converge
[-]; a local one or a widening of the ramps is tried only before them."""


def _widening(ramp, jerk, t, ratios, jmax) -> float | None:
    """Window growth that brings the worst jerk sample within its limit, or None.

    At the worst sample, ``jerk = ramp + rest``; widening the window by ``f`` divides
    the filter's part ``ramp`` by ``f`` and leaves ``rest`` (the path's curvature terms)
    unchanged, so it works only if ``|rest| < J``.
    """
    i = int(np.searchsorted(t, ratios.jerk_time))
    j = ratios.jerk_joint
    r, rest = abs(ramp[i, j]), abs(jerk[i, j] - ramp[i, j])
    if r == 0.0 or rest >= jmax[j]:
        return None
    return r / (jmax[j] - rest)


def ramp_width(limits: Limits, params: TimingParams, segment: int) -> float:
    """The initial box-filter window [s]: ``ramp_factor * max_j(a_j / J_j)`` when the
    strokes are jerk-limited (``params.stroke_jerk``), else ``params.ramp_window``.

    A zero or negative jerk limit is left to the proof (infinite W is not a timing).
    """
    if not params.stroke_jerk:
        return float(params.ramp_window)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.where(limits.jerk > 0.0, limits.acceleration / limits.jerk, np.inf)
    w = float(params.ramp_factor * np.max(r))
    if not (np.isfinite(w) and w > 0.0):
        raise TimingInfeasible(
            segment, f"jerk limits {limits.jerk.tolist()} give no acceleration ramp time"
        )
    return w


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
    corners = (
        corner_indices(q, params.corner_angle, params.reversal_fraction, params.cusp_angle)
        if moving
        else np.zeros(0, dtype=int)
    )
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
        "capped_optimum": float(sum(i["capped_optimum"] for i in infos)),
        "executed": executed,
        "executed_over_optimum": executed / optimum if optimum > 0 else 1.0,
        "retimes": int(sum(i["retimes"] for i in infos)),
        "resolves": int(sum(i["resolves"] for i in infos)),
        "grid_points": int(sum(i["grid_points"] for i in infos)),
        "velocity_ratio": max((i["velocity_ratio"] for i in infos), default=0.0),
        "acceleration_ratio": max((i["acceleration_ratio"] for i in infos), default=0.0),
        "jerk_ratio": max((i["jerk_ratio"] for i in infos), default=0.0),
        "ramp": float(sum(i["ramp"] for i in infos)),
        "warp": float(sum(i["warp"] for i in infos)),
        "time_scale": min((i["time_scale"] for i in infos), default=1.0),
    }
    return StrokeTiming(tuple(pieces), q_all[0].copy(), q_all[-1].copy(), report)
