"""Lift-offs judged against the demonstration itself (paper Sec. III-D, made adaptive).

A lift-off is a peak of the height z above the training surface whose prominence is
large relative to the recording's own lifts and noise, not above one fixed height:

1. noise: the contact samples' height noise, ``sigma = 1.4826 * median|dz| / sqrt(2)``
   over consecutive contact samples (the median absolute first difference of white
   noise is ``0.6745 * sqrt(2) * sigma``) [m];
2. candidates: peaks of z with prominence at least ``floor = max(lift_min_height,
   lift_noise_factor * sigma)``;
3. reference: the largest candidate prominence (the recording's clearest lift) [m];
4. lifts: the candidates whose prominence is at least ``max(floor,
   lift_relative_prominence * reference)``, and those at least ``lift_clear_height``
   high that do not carry on a stroke (the in-plane motion before, across and after the
   peak turns by more than ``CARRY_ON_ANGLE``: a lift between strokes returns, shifts
   across or turns back, while a bump of the height on a curved part is wiped through).

So a 1.5-3 cm contact bump on a curved part is not a lift when the real lifts are
30 cm (0.15 x 30 cm = 4.5 cm), while 1 cm lifts in a clean recording still count
(threshold ``lift_min_height``), and 3.5 cm lifts between strokes count beside one
30 cm lift.

Notation: z [m] along the outward normal, per sample, shape (N,).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .params import ExtractionParams
from .peaks import find_peaks
from .runs import true_runs

#: Scale of the median absolute first difference of white noise to its sigma [-].
MAD_DIFF_TO_SIGMA = 1.4826 / math.sqrt(2.0)


@dataclass(frozen=True)
class Lifts:
    """The lift-off peaks of a demonstration and the evidence for them.

    Attributes:
        peaks: sample indices of the lift-off peaks, shape (P,), increasing.
        prominences: their prominences [m], shape (P,).
        noise: contact height noise sigma [m].
        floor: smallest prominence considered at all [m].
        reference: largest candidate prominence (0 without candidates) [m].
        threshold: prominence a lift needs [m] (a peak of at least ``lift_clear_height``
            that does not carry on a stroke is one below it too).
        rejected: prominences of the candidate peaks that are no lift [m].
        carried_on: those of them at least ``lift_clear_height`` high that the stroke
            carries on through (bumps wiped through) [m].
    """

    peaks: np.ndarray
    prominences: np.ndarray
    noise: float
    floor: float
    reference: float
    threshold: float
    rejected: np.ndarray
    carried_on: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def to_dict(self) -> dict[str, Any]:
        """JSON-able evidence (rounded to 0.1 mm; the indices are in ``lift_peaks``)."""
        return {
            "noise": round(self.noise, 6),
            "floor": round(self.floor, 6),
            "reference": round(self.reference, 6),
            "threshold": round(self.threshold, 6),
            "prominences": [round(float(v), 4) for v in self.prominences],
            "rejected_prominences": [round(float(v), 4) for v in self.rejected],
            "carried_on_prominences": [round(float(v), 4) for v in self.carried_on],
        }


#: Largest angle between the motion before a peak, after it and across it for the peak to
#: carry on one stroke (a bump of the contact height, not a lift between strokes) [rad].
CARRY_ON_ANGLE = math.radians(30.0)
#: How long a stretch on the surface gives the direction of motion before and after a
#: peak [s]: a few cm of a stroke, so that a raster's legs (out and back) do not cancel.
CARRY_ON_WINDOW = 0.3
#: Longest excursion over the contact level taken for noise within a run on the surface
#: (0.05 s: a sample or a few at 20-100 Hz) [s].
NOISE_BLIP = 0.05
#: Shortest in-plane motion [m] of a run before or after a peak, or across it, that
#: shows a direction (noise moves a resting tool by a few mm).
CARRY_ON_MIN_MOVE = 0.01


def _without_blips(t: np.ndarray, mask: np.ndarray, keep: int) -> np.ndarray:
    """``mask`` (N,) with its False runs of at most ``NOISE_BLIP`` [s] inside it set True
    (runs at the ends and the one holding sample ``keep`` stay)."""
    out = mask.copy()
    for a, b in true_runs(~mask):
        if a > 0 and b < len(t) and not a <= keep < b and t[b] - t[a - 1] <= NOISE_BLIP:
            out[a:b] = True
    return out


def _carries_on(
    t: np.ndarray, z: np.ndarray, xy: np.ndarray, peak: int, prominence: float, contact: float
) -> bool:
    """Whether the in-plane motion goes on in one direction through the peak: along the
    run on the surface before it, across it, and along the run after it, and so too over
    the last and first ``CARRY_ON_WINDOW`` [s] of those runs. A lift between strokes
    returns, shifts across or turns back; a bump of the height on a curved part, or a hop
    over a spot, is wiped through. "On the surface" is under half of ``contact`` [m] (or of half the peak's
    height, when lower), with noise blips of up to ``NOISE_BLIP`` removed: the rise and
    descent of a lift (moving back while rising, say) do not decide."""
    level = 0.5 * min(z[peak] - 0.5 * prominence, contact)
    low = _without_blips(t, ~_without_blips(t, ~(z <= level), peak), peak)
    before, after = np.flatnonzero(low[:peak]), np.flatnonzero(low[peak:]) + peak
    if not before.size or not after.size:
        return False
    a, b = int(before[-1]), int(after[0])
    high_before = np.flatnonzero(~low[:a])
    high_after = np.flatnonzero(~low[b:]) + b
    a0 = int(high_before[-1]) + 1 if high_before.size else 0
    b1 = int(high_after[0]) - 1 if high_after.size else len(z) - 1
    a1 = max(a0, int(np.searchsorted(t, t[a] - CARRY_ON_WINDOW)))
    b2 = min(b1, int(np.searchsorted(t, t[b] + CARRY_ON_WINDOW, side="right")) - 1)
    # both the whole runs (a lift's rise does not decide) and their ends next to the peak
    # (a raster's legs out and back do not cancel) must carry on
    return _aligned(xy, a0, a, b, b1) and _aligned(xy, a1, a, b, b2)


def _aligned(xy: np.ndarray, a0: int, a: int, b: int, b1: int) -> bool:
    """Whether the moves a0 -> a, a -> b and b -> b1 point one way (``CARRY_ON_ANGLE``)."""
    moves = [xy[a] - xy[a0], xy[b] - xy[a], xy[b1] - xy[b]]
    lengths = [float(np.linalg.norm(m)) for m in moves]
    # a move too short to show a direction is left out: a run cut short by a touch-down,
    # or a hop straight up and down (then the runs before and after decide)
    pairs = [(0, 1), (1, 2)] if lengths[1] >= CARRY_ON_MIN_MOVE else [(0, 2)]
    pairs = [(i, j) for i, j in pairs if min(lengths[i], lengths[j]) >= CARRY_ON_MIN_MOVE]
    cos = math.cos(CARRY_ON_ANGLE)
    return bool(pairs) and all(
        moves[i] @ moves[j] >= cos * lengths[i] * lengths[j] for i, j in pairs
    )


def contact_noise(z: np.ndarray, contact: np.ndarray) -> float:
    """Height noise sigma of the contact samples [m] (0 with fewer than two in a row)."""
    pair = contact[1:] & contact[:-1]
    if not pair.any():
        return 0.0
    return float(MAD_DIFF_TO_SIGMA * np.median(np.abs(np.diff(z)[pair])))


def find_lifts(
    z: np.ndarray,
    contact: np.ndarray,
    params: ExtractionParams,
    t: np.ndarray | None = None,
    xy: np.ndarray | None = None,
) -> Lifts:
    """Lift-off peaks of the height z, judged against the recording's own lifts and noise.

    Args:
        z: height above the training surface, shape (N,) [m].
        contact: contact candidates, shape (N,) bool (for the noise estimate).
        params: lift_min_height, lift_noise_factor, lift_relative_prominence,
            lift_clear_height, contact_height.
        t, xy: sample times (N,) [s] and in-plane positions (N, 2) [m]; without them a
            peak under the relative threshold is no lift however prominent.
    """
    z = np.asarray(z, dtype=float)
    noise = contact_noise(z, np.asarray(contact, dtype=bool))
    floor = max(params.lift_min_height, params.lift_noise_factor * noise)
    peaks, props = find_peaks(z, prominence=floor)
    prom = np.asarray(props.get("prominences", np.zeros(0)), dtype=float)
    reference = float(prom.max()) if prom.size else 0.0
    threshold = max(floor, params.lift_relative_prominence * reference)
    keep = prom >= threshold
    carried = np.zeros(len(prom), dtype=bool)
    if t is not None and xy is not None:
        # a clear lift beside a far higher one: one that does not carry on the stroke
        for k in np.flatnonzero(~keep & (prom >= params.lift_clear_height)):
            on = _carries_on(t, z, xy, int(peaks[k]), float(prom[k]), params.contact_height)
            keep[k], carried[k] = not on, on
    return Lifts(
        peaks=peaks[keep],
        prominences=prom[keep],
        noise=noise,
        floor=floor,
        reference=reference,
        threshold=threshold,
        rejected=prom[~keep],
        carried_on=prom[carried],
    )
