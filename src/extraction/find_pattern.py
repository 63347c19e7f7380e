"""Cleaning-pattern extraction: the paper's Algorithm 1 (FINDCP) and Algorithm 2 (REJECT).

Notation: per sample, stroke-frame coordinates (a, r, z) [m] (see
:mod:`extraction.directions`); a stroke's *direction* is +1 when it progresses
along +a and -1 for the reversed strokes of a boustrophedon. A *candidate* is a
sample range of one repetition's application that could be the pattern.

Steps (Sec. III-E):

1. Filter repetitions whose median z deviates from the median of all by more
   than ``median_height_tolerance``, or that last more than ``max_length_ratio``
   times the median duration.
2. Classify the tool: uni-directional when the cross-stroke motion (peak to
   peak of r after removing a linear trend in time) of the median repetition
   stays under ``unidirectional_threshold``.
3. Candidates: uni-directional -> the middle ``middle_fraction`` (in time, a pause
   mid-stroke not counted) of each repetition; omni-directional -> the segments
   between consecutive same-side peaks of r (one full cycle; maxima and minima both),
   falling back to the middle portion when a repetition has no peaks (Algorithm 1,
   line 9).
4. REJECT (Algorithm 2) candidates whose net a displacement has the wrong sign
   for their stroke or is within ``zero_displacement_tolerance`` of zero.
5. Remove variance outliers: a candidate whose variance in a or in r is more
   than ``variance_outlier_z`` robust standard deviations from the median.
6. Choose the candidate with the smallest |r_end - r_start| (first on ties).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np

from .errors import DemonstrationRejected
from .params import ExtractionParams
from .peaks import find_peaks
from .runs import true_runs

#: Scale of the median absolute deviation that estimates a normal standard deviation [-].
MAD_TO_SIGMA = 1.4826


@dataclass(frozen=True)
class Stroke:
    """One repetition's application in the stroke frame.

    Attributes:
        index: repetition index (time order).
        start: global index of the first application sample.
        t: times, shape (n,) [s].
        arz: stroke-frame samples (a, r, z), shape (n, 3) [m].
        direction: +1 or -1 along a.
    """

    index: int
    start: int
    t: np.ndarray
    arz: np.ndarray
    direction: int

    @cached_property
    def _moments(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Prefix sums of (a, r) about their means, of their squares, and the means."""
        mean = self.arz[:, :2].mean(axis=0)
        d = self.arz[:, :2] - mean
        zero = np.zeros((1, 2))
        return np.vstack([zero, np.cumsum(d, 0)]), np.vstack([zero, np.cumsum(d * d, 0)]), mean

    def variances(self, i0: int, i1: int) -> tuple[float, float]:
        """Variance of a and of r over local samples [i0, i1] (inclusive) [m^2]."""
        s1, s2, _ = self._moments
        n = i1 + 1 - i0
        m = (s1[i1 + 1] - s1[i0]) / n
        v = (s2[i1 + 1] - s2[i0]) / n - m * m
        return float(max(v[0], 0.0)), float(max(v[1], 0.0))


@dataclass(frozen=True)
class Candidate:
    """A pattern candidate and what became of it.

    Attributes:
        repetition: repetition index it comes from.
        start, stop: global sample range, half-open.
        kind: ``"cycle"`` (between r peaks) or ``"middle"`` (middle portion).
        a_displacement: net progress a_end - a_start, times the stroke direction [m].
        r_offset: |r_end - r_start| [m].
        drift: (r_end - r_start) / (a_end - a_start), the cross-stroke drift per
            unit of progress along the stroke [-].
        var_a, var_r: variance of a and of r over the candidate [m^2].
        status: ``"chosen"``, ``"accepted"`` or ``"rejected"``.
        reason: why it was rejected (empty otherwise).
    """

    repetition: int
    start: int
    stop: int
    kind: str
    a_displacement: float
    r_offset: float
    drift: float
    var_a: float
    var_r: float
    status: str = "accepted"
    reason: str = ""

    def to_dict(self) -> dict[str, Any]:
        """JSON-able summary (floats rounded to 9 decimals)."""
        return {
            "repetition": self.repetition,
            "start": self.start,
            "stop": self.stop,
            "kind": self.kind,
            "a_displacement": round(self.a_displacement, 9),
            "r_offset": round(self.r_offset, 9),
            "drift": round(self.drift, 9),
            "var_a": round(self.var_a, 9),
            "var_r": round(self.var_r, 9),
            "status": self.status,
            "reason": self.reason,
        }


@dataclass(frozen=True)
class PatternChoice:
    """Outcome of FINDCP.

    Attributes:
        tool_class: ``"unidirectional"`` or ``"omnidirectional"``.
        points: the pattern (a, r, z) relative to its start, a-mirrored when it
            comes from a reversed stroke so that it progresses along +a, shape (M, 3) [m].
        chosen: the chosen candidate.
        candidates: every candidate considered, with its status.
        repetition_status: per repetition, ``""`` when kept, else why it was filtered.
        cross_motion: median detrended peak-to-peak r of the kept repetitions [m].
    """

    tool_class: str
    points: np.ndarray
    chosen: Candidate
    candidates: tuple[Candidate, ...]
    repetition_status: tuple[str, ...]
    cross_motion: float


def filter_repetitions(strokes: list[Stroke], params: ExtractionParams) -> list[str]:
    """Paper Sec. III-E (i) and (ii): why each repetition is filtered out, ``""`` if kept."""
    heights = np.array([float(np.median(s.arz[:, 2])) for s in strokes])
    durations = np.array([float(s.t[-1] - s.t[0]) for s in strokes])
    h_med, d_med = float(np.median(heights)), float(np.median(durations))
    out = []
    for h, d in zip(heights, durations, strict=True):
        if abs(h - h_med) > params.median_height_tolerance:
            out.append(f"median height {h:.4f} m is {abs(h - h_med):.4f} m from the median")
        elif d > params.max_length_ratio * d_med:
            out.append(
                f"lasts {d:.2f} s, more than {params.max_length_ratio} x the median {d_med:.2f} s"
            )
        else:
            out.append("")
    return out


def cross_motion(stroke: Stroke) -> float:
    """Peak-to-peak r after removing its linear trend in time [m]."""
    tt = stroke.t - stroke.t[0]
    r = stroke.arz[:, 1]
    fit = np.polyval(np.polyfit(tt, r, 1), tt)
    return float(np.ptp(r - fit))


def _make(stroke: Stroke, i0: int, i1: int, kind: str) -> Candidate:
    """Candidate from local sample range [i0, i1] (inclusive end) of a stroke."""
    first, last = stroke.arz[i0], stroke.arz[i1]
    da, dr = float(last[0] - first[0]), float(last[1] - first[1])
    var_a, var_r = stroke.variances(i0, i1)
    return Candidate(
        repetition=stroke.index,
        start=stroke.start + i0,
        stop=stroke.start + i1 + 1,
        kind=kind,
        a_displacement=stroke.direction * da,
        r_offset=abs(dr),
        drift=dr / da if da != 0.0 else 0.0,
        var_a=var_a,
        var_r=var_r,
    )


def _window_mean(t: np.ndarray, x: np.ndarray, at: np.ndarray, window: float) -> np.ndarray:
    """Time-average of x (n, k) over [at - w/2, at + w/2] clipped to [t0, t_end], (m, k)."""
    steps = 0.5 * (x[1:] + x[:-1]) * np.diff(t)[:, None]
    integral = np.vstack([np.zeros((1, x.shape[1])), np.cumsum(steps, axis=0)])
    lo = np.clip(at - 0.5 * window, t[0], t[-1])
    hi = np.clip(at + 0.5 * window, t[0], t[-1])
    span = np.maximum(hi - lo, np.finfo(float).tiny)
    area = np.column_stack(
        [
            np.interp(hi, t, integral[:, k]) - np.interp(lo, t, integral[:, k])
            for k in range(x.shape[1])
        ]
    )
    return area / span[:, None]


def moving_clock(
    stroke: Stroke, pause_speed: float = 0.02, pause_duration: float = 0.25, window: float = 0.2
) -> np.ndarray:
    """The stroke's clock [s] stopped while it pauses, shape (n,), from 0.

    A pause is a run of samples whose in-plane speed is under ``pause_speed`` [m/s] (or
    under a quarter of the stroke's median speed, for a slow stroke) for longer than
    ``pause_duration`` [s]: a demonstrator who stops mid-stroke. The speed is that between
    the positions averaged over a ``window`` [s] before and one after each sample (sensor
    noise averages out), or over half windows (sharper at the pause's ends): slow by
    either is slow. Shorter slow runs (the turn at a stroke's end) keep the clock going,
    and so does a stroke that would be paused for over half its duration (the clock is
    then the time itself).
    """
    t = stroke.t
    ar = stroke.arz[:, :2]
    if len(t) < 3 or t[-1] - t[0] <= window:
        return t - t[0]
    slow = np.zeros(len(t), dtype=bool)
    for w in (window, 0.5 * window):  # noise-proof, then sharp at the pause's ends
        ahead = _window_mean(t, ar, t + 0.5 * w, w)  # the mean over [t, t + w]
        behind = _window_mean(t, ar, t - 0.5 * w, w)  # and over [t - w, t]
        span = np.clip(t + w, t[0], t[-1]) - np.clip(t - w, t[0], t[-1])
        speed = np.linalg.norm(ahead - behind, axis=1) / np.maximum(0.5 * span, 1e-300)
        slow |= speed < min(pause_speed, 0.25 * float(np.median(speed)))
    dt = np.diff(t)
    running = np.ones(len(dt), dtype=bool)
    for a, b in true_runs(slow):
        if t[b - 1] - t[a] > pause_duration:
            running[a : b - 1] = False  # the intervals between the paused samples
    if np.sum(dt[~running]) > 0.5 * (t[-1] - t[0]):
        return t - t[0]
    return np.concatenate([[0.0], np.cumsum(np.where(running, dt, 0.0))])


def middle_portion(
    stroke: Stroke, fraction: float, params: ExtractionParams | None = None
) -> Candidate:
    """The middle ``fraction`` of a stroke in time, as a candidate; time spent in a pause
    mid-stroke does not count (:func:`moving_clock`; ``params``: pause_speed,
    pause_duration, slope_window), or the middle would be the pause."""
    p = params or ExtractionParams()
    t = moving_clock(stroke, p.pause_speed, p.pause_duration, p.slope_window)
    mid, half = 0.5 * (t[0] + t[-1]), 0.5 * fraction * (t[-1] - t[0])
    i0 = int(np.searchsorted(t, mid - half, side="left"))
    i1 = int(np.searchsorted(t, mid + half, side="right")) - 1
    if i1 - i0 < 1:
        i0, i1 = 0, len(t) - 1
    return _make(stroke, i0, i1, "middle")


def cycle_candidates(stroke: Stroke, prominence: float) -> list[Candidate]:
    """Segments between consecutive same-side peaks of r (maxima, then minima)."""
    r = stroke.arz[:, 1]
    out = []
    for side in (r, -r):
        peaks, _ = find_peaks(side, prominence=prominence)
        out += [
            _make(stroke, int(p), int(q), "cycle")
            for p, q in zip(peaks[:-1], peaks[1:], strict=True)
        ]
    return out


def reject(candidate: Candidate, params: ExtractionParams) -> str:
    """Paper Algorithm 2 (REJECT): why the candidate is rejected, ``""`` if it is not.

    The candidate must progress in the direction of its own stroke's
    application slope, by more than ``zero_displacement_tolerance``.
    """
    d = candidate.a_displacement
    if d < -params.zero_displacement_tolerance:
        return f"wrong sign: moves {d:.4f} m against its stroke's application direction"
    if d <= params.zero_displacement_tolerance:
        return f"zero displacement: net application motion {d:.4f} m"
    return ""


def variance_outliers(cands: list[Candidate], params: ExtractionParams) -> list[str]:
    """Why each candidate is a variance outlier in a or r, ``""`` if it is not.

    Robust z-score: distance from the median over the scaled median absolute
    deviation, floored at ``variance_scale_floor`` times the median so that
    near-identical candidates are not rejected for tiny differences.
    """
    out = [""] * len(cands)
    if len(cands) < params.min_outlier_candidates:
        return out
    for name in ("var_a", "var_r"):
        v = np.array([getattr(c, name) for c in cands])
        med = float(np.median(v))
        scale = max(
            MAD_TO_SIGMA * float(np.median(np.abs(v - med))), params.variance_scale_floor * med
        )
        if scale <= 0:
            continue
        for i, z in enumerate(np.abs(v - med) / scale):
            if z > params.variance_outlier_z and not out[i]:
                out[i] = f"variance outlier: {name} is {z:.1f} robust sigma from the median"
    return out


def _replace(c: Candidate, status: str, reason: str = "") -> Candidate:
    return Candidate(**{**c.__dict__, "status": status, "reason": reason})


def find_cleaning_pattern(strokes: list[Stroke], params: ExtractionParams) -> PatternChoice:
    """Paper Algorithm 1 (FINDCP, "find cleaning pattern"): the minimal cleaning pattern of
    the repetitions.

    Raises:
        DemonstrationRejected: ``no_valid_pattern`` when every candidate is rejected.
    """
    rep_status = filter_repetitions(strokes, params)
    kept = [s for s, why in zip(strokes, rep_status, strict=True) if not why]
    if not kept:
        raise DemonstrationRejected(
            "no_valid_pattern",
            "every repetition was filtered out: " + "; ".join(rep_status),
            advice="keep the tool pressed on the surface evenly in every stroke",
        )
    motion = float(np.median([cross_motion(s) for s in kept]))
    unidirectional = motion < params.unidirectional_threshold
    cands: list[Candidate] = []
    for s in kept:
        cycles = [] if unidirectional else cycle_candidates(s, params.peak_prominence)
        cands += cycles or [middle_portion(s, params.middle_fraction, params)]
    reasons = [reject(c, params) for c in cands]
    alive = [i for i, why in enumerate(reasons) if not why]
    for i, why in zip(alive, variance_outliers([cands[i] for i in alive], params), strict=True):
        reasons[i] = why
    final = [
        _replace(c, "rejected" if why else "accepted", why)
        for c, why in zip(cands, reasons, strict=True)
    ]
    ok = [i for i, c in enumerate(final) if c.status == "accepted"]
    if not ok:
        raise DemonstrationRejected(
            "no_valid_pattern",
            f"no valid cleaning pattern among {len(final)} candidate(s): "
            + "; ".join(sorted({c.reason.split(":")[0] for c in final})),
            advice="demonstrate steadier, parallel strokes that each progress along the surface",
        )
    best = min(ok, key=lambda i: (final[i].r_offset, i))
    final[best] = _replace(final[best], "chosen")
    chosen = final[best]
    stroke = next(s for s in strokes if s.index == chosen.repetition)
    local = stroke.arz[chosen.start - stroke.start : chosen.stop - stroke.start]
    points = local - local[0]
    points[:, 0] *= stroke.direction
    return PatternChoice(
        tool_class="unidirectional" if unidirectional else "omnidirectional",
        points=points,
        chosen=chosen,
        candidates=tuple(final),
        repetition_status=tuple(rep_status),
        cross_motion=motion,
    )
