"""Dense resampling of a plan between its samples, and the limits on it.

Reconstruction: on every interval [t_i, t_{i+1}] (h = t_{i+1} - t_i, s = (t - t_i) / h)
each joint follows the quintic Hermite polynomial that matches the reported position,
velocity and acceleration at both ends:

    p(s) = c0 + c1 s + c2 s^2 + c3 s^3 + c4 s^4 + c5 s^5,
    c0 = p0, c1 = h v0, c2 = h^2 a0 / 2, and with d = p1 - p0:
    c3 =  10 d - h (6 v0 + 4 v1) - h^2 (1.5 a0 - 0.5 a1)
    c4 = -15 d + h (8 v0 + 7 v1) + h^2 (1.5 a0 - a1)
    c5 =   6 d - 3 h (v0 + v1)   - h^2 (a0 - a1) / 2

This is the unique C2 interpolant of the samples of lowest degree, and it is exact for
any motion that is a polynomial of degree <= 5 on each interval. It uses only the
samples, not the planner's own interpolators (TOPP-RA's piecewise-constant path
acceleration, Ruckig's jerk-limited profiles), so an error in those cannot hide here;
its overshoot between samples is what a controller interpolating the same samples
would see.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..errors import InvalidConfig
from .item import CheckItem, judge
from .joint_limits import velocity_bound
from .plan_file import PlanData
from .replay import JointInfo
from .tolerances import CheckTolerances

#: Fraction of a resampling step by which an interval may exceed a whole number of steps
#: and still count as that number (0.01 s x 1000 Hz = 10.000000000000002 is 10 steps).
STEP_ROUNDING = 1e-9

#: Resampled instants evaluated at once (bounds memory to ~20 MB for 7 joints).
RESAMPLE_CHUNK = 50_000

#: Most resampled instants the check computes (their times and intervals take 16 bytes
#: each, 320 MB at most): a denser resampling is refused up front, naming the count.
MAX_RESAMPLED = 20_000_000


def quintic_coefficients(plan: PlanData) -> tuple[np.ndarray, np.ndarray]:
    """Per-interval coefficients c0..c5, shape (N-1, 6, n), and the spacings h, shape (N-1,) [s]."""
    p, v, a = plan.positions, plan.velocities, plan.accelerations
    h = np.diff(plan.time)[:, None]
    p0, p1, v0, v1, a0, a1 = p[:-1], p[1:], v[:-1], v[1:], a[:-1], a[1:]
    d = p1 - p0
    c = np.stack(
        [
            p0,
            h * v0,
            h**2 * a0 / 2,
            10 * d - h * (6 * v0 + 4 * v1) - h**2 * (1.5 * a0 - 0.5 * a1),
            -15 * d + h * (8 * v0 + 7 * v1) + h**2 * (1.5 * a0 - a1),
            6 * d - 3 * h * (v0 + v1) - h**2 * (a0 - a1) / 2,
        ],
        axis=1,
    )
    return c, h[:, 0]


def evaluate(
    c: np.ndarray, h: np.ndarray, s: np.ndarray, interval: np.ndarray
) -> tuple[np.ndarray, ...]:
    """Velocity, acceleration and jerk at normalized times ``s`` of intervals ``interval``.

    Args:
        c: coefficients, shape (N-1, 6, n).
        h: interval lengths, shape (N-1,) [s].
        s: normalized times in [0, 1], shape (M,).
        interval: interval index of each time, shape (M,).

    Returns:
        velocity (M, n) [rad/s], acceleration (M, n) [rad/s^2], jerk (M, n) [rad/s^3].
    """
    k = c[interval]  # (M, 6, n)
    hh = h[interval][:, None]
    s = s[:, None]
    vel = (
        k[:, 1] + s * (2 * k[:, 2] + s * (3 * k[:, 3] + s * (4 * k[:, 4] + s * 5 * k[:, 5])))
    ) / hh
    acc = (2 * k[:, 2] + s * (6 * k[:, 3] + s * (12 * k[:, 4] + s * 20 * k[:, 5]))) / hh**2
    jerk = (6 * k[:, 3] + s * (24 * k[:, 4] + s * 60 * k[:, 5])) / hh**3
    return vel, acc, jerk


def evaluate_positions(c: np.ndarray, s: np.ndarray, interval: np.ndarray) -> np.ndarray:
    """Positions (M, n) [rad] at normalized times ``s`` of intervals ``interval``."""
    k = c[interval]
    s = s[:, None]
    return k[:, 0] + s * (k[:, 1] + s * (k[:, 2] + s * (k[:, 3] + s * (k[:, 4] + s * k[:, 5]))))


def position_excess_between(
    plan: PlanData,
    ok: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    rate: float,
    coefficients: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[float, int, int, float]:
    """Largest excess of the quintic reconstruction over ``[lower, upper]`` (shape (n,) [rad];
    -inf and +inf for an unbounded joint) on its resampling at ``rate`` [Hz], positions only:
    (excess [rad], interval i (between samples i and i+1), joint, time [s]); NaN and -1 when
    no interval has two finite ends. ``coefficients``: :func:`quintic_coefficients` of
    ``plan``, when the caller has them already."""
    h = np.diff(plan.time)
    usable = ok[:-1] & ok[1:] & (h > 0) if h.size else np.zeros(0, bool)
    keep = np.flatnonzero(usable)
    if keep.size == 0:
        return float("nan"), -1, -1, float("nan")
    c, h = quintic_coefficients(plan) if coefficients is None else coefficients
    s, local = resample_times(h[keep], rate)
    interval = keep[local]
    best = (-np.inf, 0, 0)  # (excess, resampled index, joint)
    for start in range(0, s.size, RESAMPLE_CHUNK):
        part = slice(start, start + RESAMPLE_CHUNK)
        q = evaluate_positions(c, s[part], interval[part])
        excess = np.fmax(lower - q, q - upper)
        m, j = np.unravel_index(int(np.nanargmax(excess)), excess.shape)
        if excess[m, j] > best[0]:
            best = (float(excess[m, j]), start + int(m), int(j))
    value, m, j = best
    i = int(interval[m])
    return value, i, j, float(plan.time[i] + s[m] * h[i])


def densified(plan: PlanData, ok: np.ndarray, step: float) -> PlanData:
    """``plan`` with the quintic reconstruction inserted between samples farther apart
    than ``step`` [s]: each such interval split into ``ceil(h / step)`` equal parts, the
    inserted samples' positions, velocities and accelerations from the quintic, and
    ``contact`` where both ends are (what a controller interpolating the samples
    executes between them). The plan itself when no interval is longer (a 100 Hz plan at
    the default 10 ms); intervals with a non-finite end are left as they are."""
    t = plan.time
    h = np.diff(t)
    usable = ok[:-1] & ok[1:] & np.isfinite(h) & (h > 0)
    parts = np.ones(h.size, dtype=int)
    parts[usable] = np.maximum(1, np.ceil(h[usable] / step - STEP_ROUNDING)).astype(int)
    if not np.any(parts > 1):
        return plan
    total = int(parts.sum()) + 1
    if total > MAX_RESAMPLED:
        raise InvalidConfig(
            f"judging {h.sum():.4g} s every {step:g} s needs {total} samples, more than the "
            f"{MAX_RESAMPLED} allowed",
            field="geometry_period",
        )
    interval = np.repeat(np.arange(h.size), parts)
    start = np.repeat(np.cumsum(parts) - parts, parts)
    s = (np.arange(interval.size) - start) / parts[interval]
    c, hh = quintic_coefficients(plan)
    inner = s > 0.0
    positions = np.repeat(plan.positions[:-1], parts, axis=0)
    velocities = np.repeat(plan.velocities[:-1], parts, axis=0)
    accelerations = np.repeat(plan.accelerations[:-1], parts, axis=0)
    if np.any(inner):
        positions[inner] = evaluate_positions(c, s[inner], interval[inner])
        vel, acc, _ = evaluate(c, hh, s[inner], interval[inner])
        velocities[inner], accelerations[inner] = vel, acc
    contact = np.where(
        inner, plan.contact[:-1][interval] & plan.contact[1:][interval], plan.contact[:-1][interval]
    )
    return replace(
        plan,
        time=np.append(t[:-1][interval] + s * h[interval], t[-1]),
        positions=np.vstack([positions, plan.positions[-1:]]),
        velocities=np.vstack([velocities, plan.velocities[-1:]]),
        accelerations=np.vstack([accelerations, plan.accelerations[-1:]]),
        contact=np.append(contact, plan.contact[-1]),
    )


def resample_times(h: np.ndarray, rate: float) -> tuple[np.ndarray, np.ndarray]:
    """Normalized times and interval indices of a resampling at ``rate`` [Hz], ends included.

    Raises:
        InvalidConfig: more than :data:`MAX_RESAMPLED` instants, before allocating them.
    """
    counts = np.maximum(1, np.ceil(h * rate - STEP_ROUNDING))
    total = float(counts.sum())
    if not total <= MAX_RESAMPLED:
        raise InvalidConfig(
            f"resampling {h.sum():.4g} s at {rate:g} Hz needs {total:.4g} samples, more than "
            f"the {MAX_RESAMPLED} allowed",
            field="resample_rate",
        )
    counts = counts.astype(int)
    interval = np.repeat(np.arange(h.size), counts)
    start = np.repeat(np.cumsum(counts) - counts, counts)
    s = (np.arange(interval.size) - start) / counts[interval]
    # the last interval also at its end, s = 1
    return np.append(s, 1.0), np.append(interval, h.size - 1)


def check_resampled(
    plan: PlanData, info: JointInfo, ok: np.ndarray, tol: CheckTolerances
) -> list[CheckItem]:
    """Largest velocity, acceleration and jerk ratios to their limits on the dense resampling."""
    names = ("velocity_resampled", "acceleration_resampled", "jerk_resampled")
    h = np.diff(plan.time)
    usable = ok[:-1] & ok[1:] & (h > 0) if h.size else np.zeros(0, bool)
    if not np.any(usable):
        return [judge(n, np.nan, 1.0, unit="x limit", detail="no usable interval") for n in names]
    c, h = quintic_coefficients(plan)
    keep = np.flatnonzero(usable)
    s, local = resample_times(h[keep], tol.resample_rate)
    interval = keep[local]
    vbound, vsource = velocity_bound(plan, info)
    bounds = (vbound, plan.acceleration_limit, plan.jerk_limit)
    best = [(-np.inf, 0, 0, 0.0)] * 3  # (ratio, resampled index, joint, value) per quantity
    for start in range(0, s.size, RESAMPLE_CHUNK):
        part = slice(start, start + RESAMPLE_CHUNK)
        for k, values in enumerate(evaluate(c, h, s[part], interval[part])):
            ratio = np.abs(values) / bounds[k]
            m, j = np.unravel_index(int(np.argmax(ratio)), ratio.shape)
            if not ratio[m, j] <= best[k][0]:  # NaN wins, so that it is reported
                best[k] = (float(ratio[m, j]), start + int(m), int(j), float(values[m, j]))
    items = []
    for k, (name, limit) in enumerate(
        zip(names, (tol.limit_factor, tol.limit_factor, tol.limit_factor), strict=True)
    ):
        value, m, j, raw = best[k]
        i = int(interval[m])
        t = plan.time[i] + s[m] * h[i]
        lim_name = vsource[j] if k == 0 else "robot"
        detail = (
            f"t={t:.4f} s (samples {i}-{i + 1}), {plan.joint_names[j]}: "
            f"{raw:.5g} vs {lim_name} limit {bounds[k][j]:.4g}"
        )
        if k == 2:
            detail += " (the interpolant's jerk: reported; see jerk_transitions)"
        items.append(
            judge(
                name,
                value,
                None if k == 2 else limit,
                unit="x limit",
                detail=detail,
                sample=i if s[m] < 0.5 else i + 1,
            )
        )
    return items
