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
from dataclasses import dataclass
from typing import Any

import numpy as np

from .params import ExtractionParams
from .peaks import find_peaks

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
        threshold: prominence a lift needs [m].
        rejected: prominences of the candidate peaks that were too small [m].
    """

    peaks: np.ndarray
    prominences: np.ndarray
    noise: float
    floor: float
    reference: float
    threshold: float
    rejected: np.ndarray

    def to_dict(self) -> dict[str, Any]:
        """JSON-able evidence (rounded to 0.1 mm; the indices are in ``lift_peaks``)."""
        return {
            "noise": round(self.noise, 6),
            "floor": round(self.floor, 6),
            "reference": round(self.reference, 6),
            "threshold": round(self.threshold, 6),
            "prominences": [round(float(v), 4) for v in self.prominences],
            "rejected_prominences": [round(float(v), 4) for v in self.rejected],
        }


#: Largest angle between the motion before a peak, after it and across it for the peak to
#: carry on one stroke (a bump of the contact height, not a lift between strokes) [rad].
CARRY_ON_ANGLE = math.radians(30.0)


def _carries_on(
    t: np.ndarray, z: np.ndarray, xy: np.ndarray, peak: int, prominence: float, window: float
) -> bool:
    """Whether the in-plane motion goes on in one direction through the peak: before it
    (over ``window`` [s] up to where z is half-way up), across it and after it. A lift
    between strokes returns, shifts across or turns back; a bump of the height on a
    curved part is wiped through."""
    half = z[peak] - 0.5 * prominence
    below = np.flatnonzero(z <= half)
    before, after = below[below < peak], below[below > peak]
    if not before.size or not after.size:
        return False
    a, b = int(before[-1]), int(after[0])
    a0 = int(np.searchsorted(t, t[a] - window))
    b1 = int(np.searchsorted(t, t[b] + window, side="right")) - 1
    moves = (xy[a] - xy[a0], xy[b] - xy[a], xy[b1] - xy[b])
    lengths = [float(np.linalg.norm(m)) for m in moves]
    if min(lengths) <= 0.0:
        return False
    cos = math.cos(CARRY_ON_ANGLE)
    return bool(
        moves[0] @ moves[1] >= cos * lengths[0] * lengths[1]
        and moves[1] @ moves[2] >= cos * lengths[1] * lengths[2]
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
            lift_clear_height, slope_window.
        t, xy: sample times (N,) [s] and in-plane positions (N, 2) [m]; without them a
            peak under the relative threshold is no lift however prominent.
    """
    z = np.asarray(z, dtype=float)
    noise = contact_noise(z, np.asarray(contact, dtype=bool))
    floor = max(params.lift_min_height, params.lift_noise_factor * noise)
    peaks, props = find_peaks(z, prominence=floor)
    prom = np.asarray(props.get("prominences", np.zeros(0)), dtype=float)
    reference = float(prom.max()) if prom.size else 0.0
    relative = max(floor, params.lift_relative_prominence * reference)
    keep = prom >= relative
    threshold = relative
    if t is not None and xy is not None:
        # a clear lift beside a far higher one: one that does not carry on the stroke
        clear = ~keep & (prom >= params.lift_clear_height)
        for k in np.flatnonzero(clear):
            keep[k] = not _carries_on(t, z, xy, int(peaks[k]), float(prom[k]), params.slope_window)
        if clear.any():
            threshold = max(floor, min(relative, params.lift_clear_height))
    return Lifts(
        peaks=peaks[keep],
        prominences=prom[keep],
        noise=noise,
        floor=floor,
        reference=reference,
        threshold=threshold,
        rejected=prom[~keep],
    )
