"""Reported velocities and accelerations against three-point differences of the positions.

For samples i-1, i, i+1 with spacings h1 = t_i - t_{i-1}, h2 = t_{i+1} - t_i, the
derivatives of the parabola through the three positions are compared with the reported
v_i and a_i (one-sided at the first and last sample). The tolerance is explained in
:class:`planner.checks.tolerances.FiniteDifferenceTolerance`: it scales with the jerk,
the larger of the plan's jerk limit and the jerk the plan shows nearby
(:func:`local_jerk`), since a plan need not hold its jerk limit everywhere (strokes
timed with ``timing.stroke_jerk=false`` are limited in velocity and acceleration only).
That jerk is read from the column neither side of the comparison comes from: the
accelerations' for the velocities, the velocities' for the accelerations. Read from the
positions, a position moved by hand would raise its own tolerance with the jerk it
makes, and pass.
"""

from __future__ import annotations

import math

import numpy as np

from .item import CheckItem, judge
from .joint_limits import where, worst
from .plan_file import PlanData
from .tolerances import CheckTolerances


def _stencils(t: np.ndarray) -> tuple[np.ndarray, ...]:
    """Three-point stencils for every sample.

    Returns:
        idx: sample indices of the stencil, shape (N, 3).
        w1: first-derivative weights, shape (N, 3) [1/s].
        w2: second-derivative weights, shape (N, 3) [1/s^2].
        b1: velocity error bound per unit jerk, shape (N,) [s^2].
        b2: acceleration error bound per unit jerk, shape (N,) [s].
    """
    n = t.size
    centre = np.clip(np.arange(n), 1, n - 2)
    idx = np.stack([centre - 1, centre, centre + 1], axis=1)
    h1 = t[idx[:, 1]] - t[idx[:, 0]]
    h2 = t[idx[:, 2]] - t[idx[:, 1]]
    s = h1 + h2
    with np.errstate(divide="ignore", invalid="ignore"):
        w2 = np.stack([2 / (h1 * s), -2 / (h1 * h2), 2 / (h2 * s)], axis=1)
        mid = np.stack([-h2 / (h1 * s), (h2 - h1) / (h1 * h2), h1 / (h2 * s)], axis=1)
        left = np.stack([-(2 * h1 + h2) / (h1 * s), s / (h1 * h2), -h1 / (h2 * s)], axis=1)
        right = np.stack([h2 / (h1 * s), -s / (h1 * h2), (h1 + 2 * h2) / (h2 * s)], axis=1)
        b2_mid = (h1**2 + h2**2) / (3 * s)
    pos = np.arange(n)
    is_left, is_right = pos < centre, pos > centre
    w1 = np.where(is_left[:, None], left, np.where(is_right[:, None], right, mid))
    b1 = np.where(is_left, h1 * s / 6, np.where(is_right, h2 * s / 6, h1 * h2 / 6))
    b2 = np.where(is_left, (2 * h1 + h2) / 3, np.where(is_right, (h1 + 2 * h2) / 3, b2_mid))
    return idx, w1, w2, b1, b2


def local_jerk(t: np.ndarray, x: np.ndarray, order: int) -> np.ndarray:
    """Largest jerk shown around every sample by ``x``, the ``3 - order``-th derivative
    of the positions (0: positions [rad], 1: velocities, 2: accelerations), shape (N, n)
    [rad/s^3].

    ``(3 - order)! x[t_k, .., t_{k+3-order}]`` (divided difference) is the jerk averaged
    (by a B-spline) over ``[t_k, t_{k+3-order}]``; sample i takes the largest over the
    windows that overlap its stencil ``[t_{c-1}, t_{c+1}]`` (c the stencil's centre).
    Zeros with too few samples.
    """
    m = 3 - order  # the order of the divided difference
    n = t.size
    if n < m + 1 or m < 1:
        return np.zeros_like(x)
    with np.errstate(divide="ignore", invalid="ignore"):
        d = x
        for k in range(1, m + 1):
            d = (d[1:] - d[:-1]) / (t[k:] - t[:-k])[:, None]
        dm = float(math.factorial(m)) * np.abs(d)  # window k covers samples k .. k + m
    centre = np.clip(np.arange(n), 1, n - 2)
    out = np.zeros_like(x)
    for shift in range(-m, 1):  # windows k = c - m .. c
        k = np.clip(centre + shift, 0, n - m - 1)
        out = np.fmax(out, dm[k])
    return out


def check_finite_differences(
    plan: PlanData, ok: np.ndarray, tol: CheckTolerances
) -> list[CheckItem]:
    """Largest |reported - finite difference| / tolerance, for velocities and accelerations."""
    t = plan.time
    if t.size < 3:
        return [
            judge(name, np.nan, 1.0, unit="x tol", detail="fewer than 3 samples")
            for name in ("fd_velocity", "fd_acceleration")
        ]
    idx, w1, w2, b1, b2 = _stencils(t)
    h = np.diff(t)
    usable = (
        ok[idx].all(axis=1)
        & np.all(np.isfinite(w1), axis=1)
        & ((h[np.clip(idx[:, 0], 0, h.size - 1)] > 0) & (h[np.clip(idx[:, 1], 0, h.size - 1)] > 0))
    )
    q = plan.positions[idx]  # (N, 3, n)
    items = []
    for name, reported, weights, bound, spec, shown in (
        ("fd_velocity", plan.velocities, w1, b1, tol.fd_velocity, (plan.accelerations, 2)),
        ("fd_acceleration", plan.accelerations, w2, b2, tol.fd_acceleration, (plan.velocities, 1)),
    ):
        jerk = np.fmax(plan.jerk_limit[None, :], local_jerk(t, *shown))
        with np.errstate(invalid="ignore"):
            estimate = np.einsum("ik,ikj->ij", weights, q)
            error = np.abs(reported - estimate)
            allowed = (
                spec.relative * np.abs(reported)
                + spec.jerk_factor * bound[:, None] * jerk
                + tol.position_resolution * np.abs(weights).sum(axis=1)[:, None]
            )
            ratio = np.where(usable[:, None], error / allowed, np.nan)
        value, i, j = worst(ratio)
        if i < 0:
            items.append(judge(name, np.nan, 1.0, unit="x tol", detail="no usable stencil"))
            continue
        items.append(
            judge(
                name,
                value,
                1.0,
                unit="x tol",
                sample=i,
                detail=f"{where(plan, i, j)}: reported {reported[i, j]:.6g}, difference "
                f"{estimate[i, j]:.6g}, allowed {allowed[i, j]:.3g}",
            )
        )
    return items
