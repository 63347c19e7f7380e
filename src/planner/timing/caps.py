"""Path-speed caps and per-sample limits for the stroke timing (:mod:`.strokes`).

- :func:`jerk_speed_cap`: a cap from the path's own third derivative (``stroke_jerk``).
- :func:`local_speed_cap`: a cap where the dense proof found the acceleration over its
  limit, for one local TOPP-RA re-solve.
- :func:`interpolation_limits`: the proof's acceleration limits when the strokes are not
  jerk-limited: the quintic-reconstruction margin grows with the piece's own jerk.
"""

from __future__ import annotations

import numpy as np

from .inputs import Limits, TimingParams
from .segment import local_peak


def local_speed_cap(
    s: np.ndarray, pdd: np.ndarray, amax: np.ndarray, data, tol: float, shrink: float
) -> np.ndarray:
    """Path-speed cap (G,) [1/s] at toppra's grid that lowers the speed where the
    acceleration overshot ``tol`` x its limit in the proof, inf elsewhere.

    Args:
        s: path position of every proof sample (K,).
        pdd: accelerations at the samples (K, d) [rad/s^2].
        amax: their limits, (d,) or (K, d).
        data: toppra's problem data of the last solve (``gridpoints``, ``sd_vec``).
        tol: 1 + the proof's tolerance.
        shrink: extra factor (< 1) on the lowered speed.

    At a grid point within two grid intervals of an overshooting sample, the speed of
    the last solve is divided by the square root of the worst ratio there (accelerations
    scale with the speed squared) and multiplied by ``shrink``.
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.abs(pdd) / np.broadcast_to(amax, pdd.shape)
    r = np.max(np.where(np.abs(pdd) == 0.0, 0.0, r), axis=1)
    over = r > tol
    grid = np.asarray(data.gridpoints)
    sd = np.maximum(np.asarray(data.sd_vec, dtype=float), 0.0)
    need = np.ones(grid.size)
    right = np.searchsorted(grid, s[over])
    for shift in (-2, -1, 0, 1, 2):
        np.maximum.at(need, np.clip(right + shift - 1, 0, grid.size - 1), r[over])
    cap = np.full(grid.size, np.inf)
    lowered = need > 1.0
    cap[lowered] = sd[lowered] * shrink / np.sqrt(need[lowered])
    return cap


def interpolation_limits(
    t: np.ndarray, jerk: np.ndarray, limits: Limits, params: TimingParams
) -> np.ndarray:
    """Per-sample acceleration limits for the proof of a piece that is not jerk-limited,
    shape (K, n + 1) [rad/s^2] (the last column, the arc length, unlimited).

    :func:`~planner.timing.inputs.planning_limits` keeps ``interpolation_margin * J * dt``
    off each acceleration limit for the overshoot of a quintic rebuilt from the samples,
    which grows with the jerk. Where the piece's own jerk exceeds J (within the output
    period and its neighbours, :func:`~planner.timing.segment.local_peak`) the margin
    grows with it: ``(a - interpolation_margin * max(J, |jerk|) * dt) / (1 + tol)``.
    """
    peak = np.maximum(local_peak(t, jerk, params.dt), limits.jerk[None, :])
    acc = limits.acceleration[None, :] - params.interpolation_margin * peak * params.dt
    acc = acc / (1.0 + params.limit_tolerance)
    return np.column_stack([acc, np.full(len(t), np.inf)])


def jerk_speed_cap(
    spline, grid: np.ndarray, limits: Limits, params: TimingParams, v_max: float
) -> np.ndarray | None:
    """Path-speed cap from the path's own third derivative, at the grid (G,) [1/s], or None.

    The joint jerk contains ``q3(u) sd^3`` (q3 the third derivative of the joint path),
    which neither the acceleration ramps nor toppra's constraints bound: waypoints that
    turn sharply between samples (a cusp between two waypoints) have a huge q3. This
    caps ``sd <= min_j (geometric_jerk_share * J_j / |q3_j|)^(1/3)``, q3 being constant on
    each cubic piece (the smaller cap of both neighbours at a waypoint). Returns None
    when the cap never binds against the joint velocity limits and the cleaning-speed
    cap ``v_max`` [m/s] on the last spline dimension (no extra constraint then).
    """
    n = limits.dof
    q3 = np.abs(6.0 * spline.c[0][:, :n])  # (m - 1, n): constant on each cubic piece
    with np.errstate(divide="ignore"):
        share = params.geometric_jerk_share * limits.jerk[None, :]
        per_piece = np.min(np.cbrt(share / q3), axis=1)
    knots = spline.x
    last = per_piece.size - 1
    right = np.clip(np.searchsorted(knots, grid, side="right") - 1, 0, last)
    left = np.clip(np.searchsorted(knots, grid, side="left") - 1, 0, last)
    cap = np.minimum(per_piece[left], per_piece[right])
    with np.errstate(divide="ignore"):
        vlim = np.append(limits.velocity, v_max)
        by_velocity = np.min(vlim[None, :] / np.abs(spline(grid, 1)[:, : n + 1]), axis=1)
    if np.all(cap >= by_velocity):
        return None
    return np.minimum(cap, by_velocity)
