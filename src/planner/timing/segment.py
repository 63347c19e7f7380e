"""A timed segment of the plan and the dense-resampling proof of its limits.

Every segment (a TOPP-RA stroke piece or a Ruckig transition leg) starts and
ends at rest and lasts an integer number of output periods, so that segment
boundaries fall on the output sample grid.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..errors import TimingInfeasible

STEP_ROUNDING_TOL = 1e-9
"""A duration within this many output periods above a multiple of dt counts as that
multiple (floating-point noise of ``n * dt``, not a real excess)."""

Evaluator = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]
"""t (K,) [s] -> positions (K, n) [rad], velocities (K, n) [rad/s],
accelerations (K, n) [rad/s^2], contact (K,) bool."""


@dataclass(frozen=True)
class TimedSegment:
    """One rest-to-rest piece of the plan.

    Attributes:
        kind: ``"stroke"`` or ``"transition"``.
        segment: index in the plan sequence (transition 0, stroke 0, transition 1, ...;
            stroke k is segment 2k + 1, transition k is segment 2k).
        n_steps: duration in output periods (duration = n_steps * dt).
        dt: output sample period [s].
        evaluate: the state at times ``t`` in [0, duration] [s] (see :data:`Evaluator`).
    """

    kind: str
    segment: int
    n_steps: int
    dt: float
    evaluate: Evaluator

    @property
    def duration(self) -> float:
        """Duration [s]."""
        return self.n_steps * self.dt


@dataclass(frozen=True)
class LimitRatios:
    """Worst |value| / limit over a dense resampling (<= 1 + tolerance means within limits).

    Attributes:
        velocity: max over samples and joints of |qd| / vmax.
        acceleration: max of |qdd| / amax.
        velocity_joint, acceleration_joint: index of the worst joint (or extra dimension).
        velocity_time, acceleration_time: time of the worst sample [s].
        jerk, jerk_joint, jerk_time: the same for |qddd| / jmax (0 when not evaluated).
    """

    velocity: float
    acceleration: float
    velocity_joint: int
    acceleration_joint: int
    velocity_time: float
    acceleration_time: float
    jerk: float = 0.0
    jerk_joint: int = 0
    jerk_time: float = 0.0

    def within(self, tolerance: float, jerk_tolerance: float | None = None) -> bool:
        """True when all ratios are <= 1 + tolerance (the jerk's <= 1 + ``jerk_tolerance``,
        which defaults to ``tolerance``; ``inf`` leaves the jerk unchecked)."""
        jt = tolerance if jerk_tolerance is None else jerk_tolerance
        return max(self.velocity, self.acceleration) <= 1.0 + tolerance and self.jerk <= 1.0 + jt


#: Most proof samples of one segment [-]: 1000 s at 1 kHz (a stroke or a lift takes
#: seconds to a minute), about 250 MB of evaluated derivatives; more is refused before
#: anything is allocated.
MAX_PROOF_SAMPLES = 1_000_000


def dense_times(
    duration: float, period: float, extra: np.ndarray | None = None, segment: int = -1
) -> np.ndarray:
    """Sample times covering [0, duration] at ``period`` [s], with the end and ``extra`` added.

    Raises:
        TimingInfeasible: more than :data:`MAX_PROOF_SAMPLES` samples (of ``segment``).
    """
    if not duration / period <= MAX_PROOF_SAMPLES:
        raise TimingInfeasible(
            segment,
            f"a {duration:.4g} s segment would need {duration / period:.3g} proof samples at "
            f"{period:g} s, more than MAX_PROOF_SAMPLES = {MAX_PROOF_SAMPLES}",
        )
    n = int(np.floor(duration / period))
    t = np.arange(n + 1) * period
    parts = [t, [duration]]
    if extra is not None:
        parts.append(np.clip(np.asarray(extra, dtype=float), 0.0, duration))
    return np.unique(np.concatenate(parts))


def _worst(t: np.ndarray, x: np.ndarray, lim: np.ndarray) -> tuple[float, int, float]:
    """Largest |x| / lim (x (K, d), lim (d,)), its column and time; 0/0 counts as 0."""
    ax = np.abs(x)
    lim = np.asarray(lim, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = ax / np.broadcast_to(lim, x.shape)
    if not np.all(lim > 0.0):  # only a zero (or invalid) limit can make 0 / lim a NaN
        r = np.where(ax == 0.0, 0.0, r)
    i = np.unravel_index(int(np.argmax(r)), r.shape)
    return float(r[i]), int(i[1]), float(t[i[0]])


def limit_ratios(
    t: np.ndarray,
    qd: np.ndarray,
    qdd: np.ndarray,
    vmax: np.ndarray,
    amax: np.ndarray,
    qddd: np.ndarray | None = None,
    jmax: np.ndarray | None = None,
) -> LimitRatios:
    """Worst ratios of velocities (K, d), accelerations (K, d) and jerks (K, d) to limits
    (d,), or per sample (K, d).

    The jerk is optional (``qddd`` and ``jmax`` both given, or neither). A zero limit
    with a zero value gives ratio 0; a zero limit with motion gives inf.
    """
    v, vj, vt = _worst(t, qd, vmax)
    a, aj, at = _worst(t, qdd, amax)
    j, jj, jt = (0.0, 0, 0.0) if qddd is None or jmax is None else _worst(t, qddd, jmax)
    return LimitRatios(v, a, vj, aj, vt, at, j, jj, jt)


def local_peak(t: np.ndarray, x: np.ndarray, period: float) -> np.ndarray:
    """Per sample, the largest |x| within its output period and the two next to it.

    Args:
        t: sorted sample times (K,) [s], from 0.
        x: values (K, d).
        period: the output period [s]; the periods are [i * period, (i + 1) * period).

    Returns:
        (K, d): at a sample in period i, max |x| over the samples of periods i-1, i, i+1.
    """
    b = np.floor(np.asarray(t) / period + STEP_ROUNDING_TOL).astype(int)
    starts = np.flatnonzero(np.r_[True, b[1:] != b[:-1]])
    peak = np.maximum.reduceat(np.abs(x), starts, axis=0)  # one row per occupied period
    nb = np.concatenate([peak[:1], peak, peak[-1:]])
    grown = np.maximum(np.maximum(nb[:-2], nb[1:-1]), nb[2:])
    # neighbours are consecutive occupied periods: the check grid leaves none empty
    return grown[np.cumsum(np.r_[True, b[1:] != b[:-1]]) - 1]


def steps_for(duration: float, dt: float) -> int:
    """Smallest n with n * dt >= duration - STEP_ROUNDING_TOL * dt (>= 1 if duration > 0)."""
    if duration <= 0.0:
        return 0
    return max(1, int(np.ceil(duration / dt - STEP_ROUNDING_TOL)))
