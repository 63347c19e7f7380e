"""Repetition detection: contact strokes of a demonstration (paper Sec. III-D, first half).

Notation: samples are in the training-surface frame, x and y in the plane and z
along the outward normal (the contact direction), all in metres; t in seconds.
A *repetition* is the part of the demonstration between two lift-off peaks in z;
its *application* is what remains after the entry and exit motions are cut off
by thresholding the z slope over a sliding time window.

Index ranges are half-open ``(start, stop)`` sample indices into the demonstration.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .continuous import RunDecision, classify_run
from .errors import DemonstrationRejected
from .lifts import Lifts, find_lifts
from .params import ExtractionParams
from .peaks import find_peaks
from .runs import true_runs
from .touchdown import EdgeFit, refine_contact_ends

#: Why a steady contact run is left out when a longer one lies between the same lift-offs.
SHORTER_RUN = "a shorter steady contact between the same two lift-offs (see lifts)"

#: Added to the lift threshold in the advice we give, so that a user's lift clears it [m].
LIFT_ADVICE_MARGIN = 0.005


@dataclass(frozen=True)
class Segmentation:
    """The demonstration cut into repetitions and their contact applications.

    Attributes:
        t: sample times, shape (N,) [s].
        points: samples in the surface frame, shape (N, 3) [m].
        contact: contact samples, shape (N,) bool: by force when it was recorded, else
            the height band (|z| <= contact_height, narrowed by low lifts) with its
            edges moved to the touch-downs and lift-offs (``edges``).
        z_slope: z slope over the sliding window, shape (N,) [m/s].
        lift_peaks: indices of the lift-off peaks in z, shape (P,).
        lifts: the lift decision with its evidence (noise, threshold, prominences).
        runs: what every contact run between lifts holds, with the evidence
            (:class:`~extraction.continuous.RunDecision`).
        in_place: the longest in-place scrubbing run when the demonstration is one
            (no run is a stroke; it is then the one repetition and application), else None.
        repetitions: (start, stop) sample ranges between lift peaks that hold a
            contact application, one per stroke, in time order.
        applications: (start, stop) trimmed contact range of each repetition.
        dropped: (start, stop, reason) for parts that touched the surface but
            were too short to be a stroke.
        edges: the band edges moved to a touch-down or lift-off
            (:func:`~extraction.touchdown.refine_contact_ends`), in time order.
    """

    t: np.ndarray
    points: np.ndarray
    contact: np.ndarray
    z_slope: np.ndarray
    lift_peaks: np.ndarray
    repetitions: tuple[tuple[int, int], ...]
    applications: tuple[tuple[int, int], ...]
    dropped: tuple[tuple[int, int, str], ...] = ()
    lifts: Lifts | None = None
    runs: tuple[RunDecision, ...] = ()
    in_place: RunDecision | None = None
    edges: tuple[EdgeFit, ...] = ()

    @property
    def strokes(self) -> int:
        """Number of contact strokes found."""
        return len(self.applications)


def window_slope(t: np.ndarray, z: np.ndarray, window: float) -> np.ndarray:
    """Slope of z over a centred time window, robust to irregular sampling.

    Args:
        t: sample times, shape (N,), strictly increasing [s].
        z: values, shape (N,) [m].
        window: window length [s]; clipped at the ends of the recording.

    Returns:
        (z(t + w/2) - z(t - w/2)) / (window actually spanned), shape (N,) [m/s],
        with z linearly interpolated in time.
    """
    lo = np.maximum(t - 0.5 * window, t[0])
    hi = np.minimum(t + 0.5 * window, t[-1])
    span = np.maximum(hi - lo, np.finfo(float).tiny)
    return (np.interp(hi, t, z) - np.interp(lo, t, z)) / span


def _application(
    t: np.ndarray,
    pts: np.ndarray,
    ok: np.ndarray,
    contact: np.ndarray,
    start: int,
    stop: int,
    params: ExtractionParams,
) -> tuple[tuple[int, int] | None, str, float, list[tuple[int, int]]]:
    """Trimmed application range inside one repetition, or None and why not, how
    long its touch lasts [s], and the other (shorter) runs of steady contact.

    The longest (in time) run of steady contact samples (``ok``), after bridging gaps
    shorter than ``max_contact_gap`` (sensor glitches): a low hover before or
    after the stroke is a separate, shorter run. Its touch lasts as long as the run of
    ``contact`` around it: the touch-down and the lift-off the steadiness trims off are
    part of the contact (a fast stroke of 0.4 s loses about 0.15 s to them).
    """
    runs = [(start + a, start + b) for a, b in true_runs(ok[start:stop])]
    if not runs:
        touches = [t[start + b - 1] - t[start + a] for a, b in true_runs(contact[start:stop])]
        if not touches:
            return None, "no contact", 0.0, []
        touch = float(max(touches))
        if touch < params.min_application_duration:
            return None, f"contact shorter than {params.min_application_duration} s", touch, []
        return None, "no steady contact (the height changes throughout the touch)", touch, []
    merged = [runs[0]]
    for a, b in runs[1:]:
        if t[a] - t[merged[-1][1] - 1] <= params.max_contact_gap:
            merged[-1] = (merged[-1][0], b)
        else:
            merged.append((a, b))
    a0, a1 = max(merged, key=lambda r: (t[r[1] - 1] - t[r[0]], -r[0]))
    others = [r for r in merged if r != (a0, a1)]
    c0, c1 = a0, a1
    while c0 > start and contact[c0 - 1]:
        c0 -= 1
    while c1 < stop and contact[c1]:
        c1 += 1
    touch = float(t[c1 - 1] - t[c0])
    return *_checked(t, pts, a0, a1, params, touch), touch, others


def _checked(
    t: np.ndarray,
    pts: np.ndarray,
    a0: int,
    a1: int,
    params: ExtractionParams,
    touch: float | None = None,
) -> tuple[tuple[int, int] | None, str]:
    """The range [a0, a1) when it is long enough (in time and in the plane) for a stroke.

    ``touch``: how long the contact around it lasts [s] (default: the range's own
    duration).
    """
    duration = float(t[a1 - 1] - t[a0]) if touch is None else touch
    if a1 - a0 < 2 or duration < params.min_application_duration:
        return None, f"contact shorter than {params.min_application_duration} s"
    extent = float(np.linalg.norm(np.ptp(pts[a0:a1, :2], axis=0)))
    if extent < params.min_application_length:
        return None, f"in-plane motion {extent:.3f} m < {params.min_application_length} m"
    return (a0, a1), ""


def _force_bounds(t: np.ndarray, z: np.ndarray, pressed: np.ndarray, gap: float) -> np.ndarray:
    """The highest sample of every break in pressing that lasts longer than ``gap`` [s]."""
    out = []
    for a, b in true_runs(~pressed):
        if a > 0 and b < len(t) and t[b - 1] - t[a] > gap:
            out.append(a + int(np.argmax(z[a:b])))
    return np.asarray(out, dtype=int)


def segment(
    t: np.ndarray,
    points: np.ndarray,
    params: ExtractionParams,
    pressed: np.ndarray | None = None,
) -> Segmentation:
    """Find lift-off peaks, repetitions and trimmed contact applications.

    The paper's path cuts at lift-offs; then every contact run is classified
    (:func:`extraction.continuous.classify_run`): a run that reverses is split into
    its legs (continuous rasters, boustrophedon, mixed demonstrations), and a run
    that scrubs in place makes the demonstration an in-place one when no run is a
    stroke.

    Args:
        t: sample times, shape (N,), strictly increasing [s].
        points: samples in the training-surface frame, shape (N, 3) [m].
        params: thresholds (lift_*, contact_height, slope_window, reversal_*, scrub_*).
        pressed: contact decided by force (:mod:`extraction.force_contact`), shape
            (N,) bool, or None: then contact is a height band and strokes end at lifts.
            With it, contact is where the tool presses and strokes end at every break
            in pressing longer than ``max_contact_gap``.

    Raises:
        DemonstrationRejected: ``no_contact`` (nothing within contact_height of
            z = 0), ``no_structure`` (continuous contact whose legs are not parallel
            and no strokes otherwise), ``no_lift`` (one continuous contact that neither
            reverses nor scrubs in place) or ``too_few_strokes`` (fewer than
            ``min_strokes``).
    """
    t = np.asarray(t, dtype=float)
    pts = np.asarray(points, dtype=float)
    z = pts[:, 2]
    contact = np.abs(z) <= params.contact_height if pressed is None else np.asarray(pressed)
    if not contact.any():
        raise DemonstrationRejected(
            "no_contact",
            f"the tool never touches the training surface (lowest point {z.min():.3f} m "
            f"above it, contact is within {params.contact_height} m)",
            advice="check the training surface height and press the tool onto the surface",
        )
    lifts = find_lifts(z, contact, params, t, pts[:, :2])
    peaks = lifts.peaks
    slope = window_slope(t, z, params.slope_window)
    edges: tuple[EdgeFit, ...] = ()
    if pressed is not None:  # force decides: no height band, no slope trim
        peaks = _force_bounds(t, z, contact, params.max_contact_gap)
        ok = contact
    else:
        if peaks.size:  # low lifts: the band must not hold them
            contact = np.abs(z) <= contact_band(lifts, params)
        contact, edges = refine_contact_ends(t, z, contact, params)
        ok = contact & (np.abs(slope) <= params.slope_threshold)
    bounds = [0, *peaks.tolist(), len(t)]
    reps: list[tuple[int, int]] = []
    apps: list[tuple[int, int]] = []
    dropped: list[tuple[int, int, str]] = []
    runs: list[RunDecision] = []
    scrubs: list[RunDecision] = []
    for start, stop in zip(bounds[:-1], bounds[1:], strict=True):
        app, why, touch, others = _application(t, pts, ok, contact, start, stop, params)
        dropped += [(a, b, SHORTER_RUN) for a, b in others]
        if app is None:
            if contact[start:stop].any():
                dropped.append((start, stop, why))
            continue
        run = classify_run(t, pts, app[0], app[1], params)
        runs.append(run)
        if run.kind == "in_place":
            scrubs.append(run)
            continue
        if run.kind == "scribble":
            dropped.append((app[0], app[1], "scribble: " + run.reason))
            continue
        legs = run.kind == "legs"
        pieces = run.legs.legs if legs else (app,)
        dropped += list(run.short_legs)
        for a0, a1 in pieces:
            leg, why = _checked(t, pts, a0, a1, params, None if legs else touch)
            if leg is None:
                dropped.append((a0, a1, why))
            else:
                reps.append((start, stop) if run.kind == "stroke" else (a0, a1))
                apps.append(leg)
    in_place = None
    if scrubs and not apps:
        in_place = max(scrubs, key=lambda r: (t[r.stop - 1] - t[r.start], -r.start))
        reps, apps = [(in_place.start, in_place.stop)], [(in_place.start, in_place.stop)]
        dropped += [(r.start, r.stop, "a shorter scrub") for r in scrubs if r is not in_place]
    else:
        dropped += [(r.start, r.stop, "scrubbing in place among strokes") for r in scrubs]
    seg = Segmentation(
        t=t,
        points=pts,
        contact=contact,
        z_slope=slope,
        lift_peaks=peaks,
        repetitions=tuple(reps),
        applications=tuple(apps),
        dropped=tuple(sorted(dropped)),
        lifts=lifts,
        runs=tuple(runs),
        in_place=in_place,
        edges=tuple(sorted(edges, key=lambda e: e.index)),
    )
    if in_place is None and seg.strokes < params.min_strokes:
        _reject_too_few(seg, params)
    return seg


def contact_band(lifts: Lifts | None, params: ExtractionParams) -> float:
    """Half-height of the contact band [m]: ``contact_height``, narrowed to
    ``contact_lift_fraction`` of the lowest lift kept (a 1 cm lift must not stay inside a
    1 cm band)."""
    if lifts is None or not lifts.prominences.size:
        return params.contact_height
    return min(params.contact_height, params.contact_lift_fraction * lifts.prominences.min())


def _reject_too_few(seg: Segmentation, params: ExtractionParams) -> None:
    """Raise the right rejection for a demonstration with too few strokes."""
    scribbles = [r for r in seg.runs if r.kind == "scribble"]
    if scribbles:
        raise DemonstrationRejected(
            "no_structure",
            f"continuous contact without a repeated structure: {scribbles[0].reason}; "
            f"found {seg.strokes} stroke(s)",
            advice="wipe in parallel strokes (back and forth, or lifting between them) or "
            "scrub one spot with a steady periodic motion",
        )
    threshold = seg.lifts.threshold if seg.lifts is not None else params.lift_min_height
    lift_cm = math.ceil(100 * (threshold + LIFT_ADVICE_MARGIN))
    merged = False
    for a0, a1 in seg.applications:
        bumps, _ = find_peaks(seg.points[a0:a1, 2], prominence=params.partial_lift_height)
        if bumps.size:
            merged = True
    if merged:
        raise DemonstrationRejected(
            "no_lift",
            f"no lift-off between strokes: found {seg.strokes} continuous contact stroke(s) "
            f"with attempted lifts that stay in contact",
            advice=f"lift the tool at least {lift_cm} cm between repetitions, or wipe back "
            "and forth in parallel strokes",
        )
    dropped = ""
    if seg.dropped:
        a, _, why = seg.dropped[0]
        dropped = f" ({len(seg.dropped)} contact(s) left out; the first, at sample {a}: {why})"
    rejected = ""
    if seg.lifts is not None and seg.lifts.rejected.size:
        rejected = (
            f"; {seg.lifts.rejected.size} peak(s) of up to {seg.lifts.rejected.max():.3f} m "
            f"were not taken for lift-offs (they need {seg.lifts.threshold:.3f} m, or "
            "lift_clear_height where the motion returns, shifts or turns around them: "
            "lift_min_height, lift_relative_prominence, lift_clear_height)"
        )
    raise DemonstrationRejected(
        "too_few_strokes",
        f"found {seg.strokes} contact stroke(s), need at least {params.min_strokes}"
        f"{dropped}{rejected}",
        advice="demonstrate several parallel strokes that cover the surface (lifting between "
        "them or wiping back and forth), or scrub one spot periodically",
    )
