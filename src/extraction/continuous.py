"""What one run of steady contact holds: one stroke, several strokes, or scrubbing in place.

The paper's segmentation cuts the demonstration at lift-offs, so every contact run is
one stroke. People also wipe without lifting; :func:`classify_run` decides, with its
evidence, what a contact run is:

* ``"stroke"``: it travels one way (no reversal at the stroke scale): the paper's case;
* ``"legs"``: it reverses (a raster, boustrophedon, or back and forth over one strip):
  each leg between reversals is a stroke (:mod:`extraction.reversals`);
* ``"in_place"``: it travels less than ``reversal_min_length`` and its motion is
  periodic without net progress (:mod:`extraction.scrubbing`);
* ``"scribble"``: it reverses, but its legs are not parallel (median angle from their
  common direction over ``leg_max_angle``) or not straight at the stroke scale (median
  bend over ``leg_max_bend``): no repeated structure to learn.

Notation: surface-frame samples (x, y, z) [m], t [s]; half-open global index ranges.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .params import ExtractionParams
from .reversals import Legs, moving_average, split_legs
from .scrubbing import Periodicity, periodicity


@dataclass(frozen=True)
class RunDecision:
    """What a contact run is, and why.

    Attributes:
        start, stop: the run, half-open global indices.
        kind: ``"stroke"``, ``"legs"``, ``"in_place"`` or ``"scribble"``.
        legs: the reversal analysis (axis, travel, reversal points, legs).
        leg_angles: per leg, the angle of its net motion from the common axis [rad].
        leg_bends: per leg, the deviation of its smoothed path from a straight chord,
            over the chord's length [-].
        short_legs: (start, stop, reason) of the legs lasting less than
            ``leg_min_duration_ratio`` x the median leg: returns and turns, not strokes.
        periodicity: the period analysis, when the run travels too little for a stroke.
    """

    start: int
    stop: int
    kind: str
    legs: Legs
    leg_angles: tuple[float, ...] = ()
    leg_bends: tuple[float, ...] = ()
    short_legs: tuple[tuple[int, int, str], ...] = ()
    periodicity: Periodicity | None = None
    reason: str = field(default="")

    def to_dict(self, xy: np.ndarray) -> dict[str, Any]:
        """JSON-able evidence; reversal points with their surface-frame (x, y) [m]."""
        out: dict[str, Any] = {
            "range": [self.start, self.stop],
            "kind": self.kind,
            "travel": round(self.legs.travel, 6),
            "reversal_threshold": round(self.legs.threshold, 6),
            "reversals": [
                {"index": int(i), "xy": [round(float(v), 6) for v in xy[i]]}
                for i in self.legs.reversals
            ],
            "legs": [list(r) for r in self.legs.legs],
            "leg_angles": [round(a, 6) for a in self.leg_angles],
            "leg_bends": [round(b, 6) for b in self.leg_bends],
            "reason": self.reason,
        }
        if self.periodicity is not None:
            out["periodicity"] = self.periodicity.to_dict()
        return out


def _leg_shapes(
    t: np.ndarray, xy: np.ndarray, legs: Legs, params: ExtractionParams
) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Per leg, the angle of its smoothed net motion from the common axis, in [0, pi/2]
    [rad], and its bend: the peak-to-peak deviation of the smoothed path from its chord,
    over the chord's length [-] (a stroke is straight at the stroke scale).

    The smoothing window is ``max(reversal_smoothing, leg_bend_smoothing)`` [s], at most
    ``leg_bend_window_fraction`` of the leg's duration.
    """
    angles, bends = [], []
    wide = max(params.reversal_smoothing, params.leg_bend_smoothing)
    for a, b in legs.legs:
        window = min(wide, params.leg_bend_window_fraction * float(t[b - 1] - t[a]))
        sm = moving_average(t[a:b], xy[a:b], window)
        d = sm[-1] - sm[0]
        norm = float(np.linalg.norm(d))
        cos = abs(float(d @ legs.axis)) / norm if norm > 0 else 1.0
        angles.append(math.acos(min(1.0, cos)))
        normal = np.array([-d[1], d[0]]) / norm if norm > 0 else np.zeros(2)
        bends.append(float(np.ptp((sm - sm[0]) @ normal)) / norm if norm > 0 else math.inf)
    return tuple(angles), tuple(bends)


def classify_run(
    t: np.ndarray, points: np.ndarray, start: int, stop: int, params: ExtractionParams
) -> RunDecision:
    """Decide what the contact run [start, stop) holds (see the module docstring)."""
    xy = points[:, :2]
    legs = split_legs(t, xy, start, stop, params)
    if len(legs.legs) >= 2:
        durations = np.array([t[b - 1] - t[a] for a, b in legs.legs])
        floor = params.leg_min_duration_ratio * float(np.median(durations))
        keep = durations >= floor
        short = tuple(
            (a, b, f"a short leg ({d:.2f} s < {floor:.2f} s): a return or a turn")
            for (a, b), d, k in zip(legs.legs, durations, keep, strict=True)
            if not k
        )
        legs = dataclasses.replace(
            legs, legs=tuple(r for r, k in zip(legs.legs, keep, strict=True) if k)
        )
        angles, bends = _leg_shapes(t, xy, legs, params)
        median = float(np.median(angles)) if angles else 0.0
        bend = float(np.median(bends)) if bends else 0.0
        why = ""
        if len(legs.legs) < 2:
            pass  # one stroke and its returns: nothing to compare
        elif median > params.leg_max_angle:
            why = (
                f"legs {math.degrees(median):.0f}° (median) from their common direction, "
                f"more than {math.degrees(params.leg_max_angle):.0f}°"
            )
        elif bend > params.leg_max_bend:
            why = (
                f"legs bend by {bend:.2f} of their length (median), more than {params.leg_max_bend}"
            )
        kind = "scribble" if why else "legs"
        return RunDecision(start, stop, kind, legs, angles, bends, short_legs=short, reason=why)
    if legs.travel < params.reversal_min_length:
        per = periodicity(t[start:stop], xy[start:stop], params)
        if per.in_place:
            return RunDecision(start, stop, "in_place", legs, periodicity=per)
        return RunDecision(start, stop, "stroke", legs, periodicity=per, reason=per.reason)
    return RunDecision(start, stop, "stroke", legs)
