"""Demonstration -> cleaning pattern: the paper's whole learning method (Sec. III-D, III-E, V).

Data flow::

    Demonstration (world) --[outliers.replace_outliers]--> tracking outliers replaced
      --[estimate_surface, when no surface is given]--> Surface
      --[Surface.to_surface]--> surface-frame samples
      --[surface_shape.fit_height_map; on a curved part]--> heights above the fitted quadric
      --[segmentation.segment]--> repetitions, trimmed applications
      --[directions.find_directions]--> axes, signs, stroke frame (PCA)
      --[find_pattern.find_cleaning_pattern]--> Algorithm 1 / 2 -> CleaningPattern

With PCA on, an omni-directional pattern gets one refinement: loops and zigzags
bias the principal axis of a short stroke, so the stroke frame is turned by the
median cross-stroke drift of the accepted whole cycles and FINDCP (find_cleaning_pattern) runs again
(``cycle_drift``; at most ``max_drift_correction``).

Notation: (x, y, z) surface frame [m]; (a, r, z) stroke frame [m]; t [s].
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .demonstration import Demonstration
from .directions import Directions, find_directions, neighbour_spacing, refine
from .errors import DemonstrationRejected, ExtractionError, InvalidInput
from .estimate import SurfaceEstimate, estimate_surface
from .find_pattern import Candidate, PatternChoice, Stroke, find_cleaning_pattern
from .force_contact import ForceContact, force_contact
from .in_place import scrub_pattern
from .outliers import Outliers, replace_outliers
from .params import JSON_DECIMALS, ExtractionParams, jsonable
from .pattern import CleaningPattern
from .plain import plain
from .segmentation import Segmentation, contact_band, segment
from .surface import Surface
from .surface_shape import HeightMap, fit_height_map


@dataclass(frozen=True)
class ExtractionResult:
    """Everything extraction found, for the pattern file, diagnostics and figures.

    Attributes:
        pattern: the cleaning pattern.
        surface: the training surface used (given or estimated).
        segmentation: per-sample surface-frame points, contact mask, lift peaks,
            repetition and application ranges (Fig. 4).
        directions: axes, signs, line-fit slopes, PCA angle.
        candidates: every pattern candidate with its status and reason (Fig. 5).
        estimate: the surface estimate, or None when the surface was given.
    """

    pattern: CleaningPattern
    surface: Surface
    segmentation: Segmentation
    directions: Directions
    candidates: list[Candidate]
    estimate: SurfaceEstimate | None = None


#: Smallest repetition_spacing written when the spacing comes from the tool [m] (> 0).
MIN_PLACEHOLDER_SPACING = 0.001


def validate_demonstration(demo: Demonstration, params: ExtractionParams) -> None:
    """Raise :class:`InvalidInput` for a demonstration the method cannot read."""
    t, p = np.asarray(demo.t), np.asarray(demo.position)
    if len(t) < params.min_samples:
        raise InvalidInput(
            f"{len(t)} samples, need at least {params.min_samples}", source=demo.source
        )
    for name, arr in (("t", t), ("position", p), ("orientation", demo.orientation)):
        bad = np.flatnonzero(~np.all(np.isfinite(np.reshape(arr, (len(t), -1))), axis=1))
        if bad.size:
            raise InvalidInput("NaN or Inf", source=demo.source, row=int(bad[0]) + 2, field=name)
    step = np.flatnonzero(np.diff(t) <= 0)
    if step.size:
        raise InvalidInput(
            f"time is not strictly increasing ({t[step[0]]} then {t[step[0] + 1]})",
            source=demo.source,
            row=int(step[0]) + 3,
            field="t",
        )


def _strokes(seg: Segmentation, dirs: Directions) -> list[Stroke]:
    out = []
    for k, (a0, a1) in enumerate(seg.applications):
        ar = dirs.to_stroke(seg.points[a0:a1, :2])
        arz = np.column_stack([ar, seg.points[a0:a1, 2]])
        out.append(Stroke(k, a0, seg.t[a0:a1], arz, int(dirs.stroke_signs[k])))
    return out


def cycle_drift(choice: PatternChoice, params: ExtractionParams) -> float:
    """Stroke-frame correction [rad]: median atan(drift) of the accepted omni cycles.

    Zero when PCA is off, the tool is uni-directional, no cycle was accepted, or
    the drift exceeds ``max_drift_correction``.
    """
    if not params.use_pca or choice.tool_class != "omnidirectional":
        return 0.0
    drifts = [c.drift for c in choice.candidates if c.kind == "cycle" and c.status != "rejected"]
    if not drifts:
        return 0.0
    phi = math.atan(float(np.median(drifts)))
    return phi if abs(phi) <= params.max_drift_correction else 0.0


def _common_diagnostics(
    seg: Segmentation,
    est: SurfaceEstimate | None,
    shape: HeightMap,
    force: ForceContact | None,
    outliers: Outliers,
) -> dict[str, Any]:
    """Diagnostics of the segmentation and the surface (every kind of pattern)."""
    diag: dict[str, Any] = {
        "repetitions_found": seg.strokes,
        "repetition_ranges": [list(r) for r in seg.repetitions],
        "application_ranges": [list(r) for r in seg.applications],
        "dropped_contacts": [{"range": [a, b], "reason": why} for a, b, why in seg.dropped],
        "lift_peaks": seg.lift_peaks.tolist(),
        "lifts": seg.lifts.to_dict() if seg.lifts is not None else None,
        "contact_runs": [r.to_dict(seg.points[:, :2]) for r in seg.runs],
        "surface_estimated": est is not None,
        "surface_shape": shape.to_dict(),
        "contact_signal": "height" if force is None else "force",
        "contact_edges": [e.to_dict() for e in seg.edges],
        "force_contact": None if force is None else force.to_dict(),
        "tracking_outliers": outliers.to_dict(seg.t),
    }
    if est is not None:
        diag["surface_estimate"] = est.to_dict()
    return diag


def _diagnostics(
    seg: Segmentation,
    dirs: Directions,
    choice: PatternChoice,
    est: SurfaceEstimate | None,
    shape: HeightMap,
    force: ForceContact | None,
    outliers: Outliers,
) -> dict[str, Any]:
    rejected_reps = [
        {"repetition": k, "range": list(seg.applications[k]), "reason": why}
        for k, why in enumerate(choice.repetition_status)
        if why
    ]
    diag = _common_diagnostics(seg, est, shape, force, outliers)
    diag.update(
        {
            "rejected_repetitions": rejected_reps,
            "line_fit_slopes": dirs.slopes.tolist(),
            "stroke_signs": dirs.stroke_signs.tolist(),
            "alternating": dirs.alternating,
            "same_strip": dirs.same_strip,
            "pca_stroke_angle": dirs.pca_angle,
            "off_axis_angle": dirs.off_axis_angle,
            "stroke_frame_rotation": dirs.rotation,
            "cross_stroke_motion": choice.cross_motion,
            "candidates_considered": len(choice.candidates),
            "candidates_rejected": [
                c.to_dict() for c in choice.candidates if c.status == "rejected"
            ],
            "chosen_candidate": choice.chosen.to_dict(),
        }
    )
    return jsonable(diag)


def _require_type(value: object, kind: type, name: str, advice: str) -> None:
    """An :class:`InvalidInput` naming ``name`` unless ``value`` is a ``kind``."""
    if not isinstance(value, kind):
        raise InvalidInput(
            f"expected a {kind.__name__}, got {type(value).__name__} {value!r:.60} (use {advice})",
            field=name,
        )


#: A given training surface whose plane is farther than this from the motion's own (the
#: estimate) is named in a rejection's advice [rad]: 5 degrees is more than a table's
#: tilt or a file's rounding and less than any slope worth recording as one.
OWN_PLANE_ANGLE = math.radians(5.0)


def _own_plane(demo: Demonstration, surface: Surface, params: ExtractionParams) -> str | None:
    """How the motion's own plane (:func:`estimate_surface`) differs from the given
    ``surface``, when by more than ``OWN_PLANE_ANGLE`` or ``contact_height`` along its
    normal at the estimate's origin; None when it does not, or cannot be estimated."""
    try:
        est = estimate_surface(demo.t, demo.position, params, demo.orientation)
    except ExtractionError:
        return None
    n = np.asarray(surface.normal, dtype=float)
    angle = math.acos(min(1.0, abs(float(np.dot(est.normal, n)))))
    offset = abs(float(np.dot(np.subtract(est.surface.origin, surface.origin), n)))
    if angle <= OWN_PLANE_ANGLE and offset <= params.contact_height:
        return None
    if angle > OWN_PLANE_ANGLE:
        return f"{math.degrees(angle):.0f} degrees from the given training surface"
    return f"{100.0 * offset:.1f} cm from the given training surface along its normal"


def _require_outward(height: np.ndarray, params: ExtractionParams) -> None:
    """InvalidInput (field ``normal``) when the motion lies on the given surface's inward
    side: it leaves the contact band (``contact_height``) only below the surface, by more
    than twice that band. A tool cannot move inside the table: the normal points away
    from the tool (or the surface sits above the motion), and the lifts would be read as
    the contact."""
    z = np.asarray(height, dtype=float)
    band = params.contact_height
    if float(z.max()) <= band and float(z.min()) < -2.0 * band:
        raise InvalidInput(
            f"the demonstration lies on the training surface's inward side (down to "
            f"{-float(z.min()):.3f} m below it, never more than {plain(band)} m above): its "
            "normal must point out of the surface, toward the tool (or the surface sits "
            "above the motion)",
            field="normal",
        )


def _surface_frame(
    demo: Demonstration, surface: Surface, est: SurfaceEstimate | None, params: ExtractionParams
) -> tuple[np.ndarray, HeightMap, ForceContact | None]:
    """The samples in the surface frame [m] (z above a curved part's fitted shape), that
    shape, and the force contact (None without force)."""
    local = surface.to_surface(demo.position)
    if est is None:
        _require_outward(local[:, 2], params)
    shape = fit_height_map(demo.t, local, params)
    if shape.curved:  # contact is the height above the fitted part, not above its plane
        local[:, 2] -= shape.height(local[:, :2])
        shape = dataclasses.replace(shape, used=True)
    force = force_contact(demo.t, demo.extras, np.asarray(surface.normal), local[:, 2], params)
    return local, shape, force


def extract_pattern(
    demo: Demonstration,
    surface: Surface | None = None,
    params: ExtractionParams = ExtractionParams(),  # noqa: B008 (frozen, immutable default)
) -> ExtractionResult:
    """Extract the cleaning pattern of one demonstration.

    Args:
        demo: the demonstration, world-frame contact-point positions over time.
        surface: the training surface; estimated from the demonstration when None.
        params: the thresholds.

    Raises:
        InvalidInput: too few samples, NaN / Inf, non-increasing time; an argument of the
            wrong type (a file name where a loaded demonstration or surface belongs).
        DemonstrationRejected: nothing to learn (``reason`` tags: no_contact,
            no_structure, no_lift, too_few_strokes, strokes_off_axis, no_valid_pattern).
    """
    _require_type(demo, Demonstration, "demo", "load_demonstration(path)")
    if surface is not None:
        _require_type(surface, Surface, "surface", "load_surface(path)")
    _require_type(params, ExtractionParams, "params", "ExtractionParams(...)")
    validate_demonstration(demo, params)
    demo, outliers = replace_outliers(demo, params)
    est = None
    if surface is None:
        est = estimate_surface(demo.t, demo.position, params, demo.orientation)
        surface = est.surface
    local, shape, force = _surface_frame(demo, surface, est, params)
    pressed = None if force is None else force.contact
    try:
        seg = segment(demo.t, local, params, pressed)
        band = contact_band(seg.lifts, params)
        if est is not None and pressed is None and not shape.used and band < params.contact_height:
            # Low lifts: the estimate's band held the returns in the air, which lift the
            # plane (by their motion along it); estimate it again with the narrower band.
            # Not on a curved part: its heights leave a narrow band (a cylinder's 2 cm sag
            # flipped the plane).
            narrow = dataclasses.replace(params, contact_height=band)
            est = estimate_surface(demo.t, demo.position, narrow, demo.orientation)
            surface = est.surface
            local, shape, force = _surface_frame(demo, surface, est, params)
            seg = segment(demo.t, local, params, pressed)
    except DemonstrationRejected as exc:
        if exc.reason == "no_contact" and force is not None:
            raise DemonstrationRejected(
                "no_contact",
                f"the force never moves {plain(force.on)} N from its level in the air "
                f"(column '{force.signal}': level {force.baseline:.3g} in the air, largest "
                f"departure {force.peak:.3g})",
                advice="check the force column's unit (N) and its sensor, or decide contact "
                "from the height with --set use_force=false",
            ) from None
        if est is not None:
            raise
        other = _own_plane(demo, surface, params)
        if other is not None:
            # A given surface that is not the plane the tool moved along (a level file
            # for a slope or a wall, a table height off by centimetres).
            raise DemonstrationRejected(
                exc.reason,
                exc.message,
                advice=f"the motion's own plane is {other}: leave the training surface out "
                "(--surface) to estimate it, or correct its file",
            ) from None
        if exc.reason != "no_contact":
            raise
        # A given surface the motion never comes near (a curved part's lowest plane under
        # a scrubbed spot): the estimate may find it.
        raise DemonstrationRejected(
            "no_contact",
            exc.message,
            advice=f"{exc.advice}, or leave the training surface out (--surface) to estimate it "
            "from the motion (the plane the tool moves along)",
        ) from None
    if seg.in_place is not None:
        diag = _common_diagnostics(seg, est, shape, force, outliers)
        pattern, dirs, cands = scrub_pattern(seg, surface, diag, params)
        return ExtractionResult(pattern, surface, seg, dirs, cands, est)
    dirs = find_directions(seg, params)
    strokes = _strokes(seg, dirs)
    choice = find_cleaning_pattern(strokes, params)
    correction = cycle_drift(choice, params)
    if correction:
        dirs = refine(dirs, seg, correction, params)
        strokes = _strokes(seg, dirs)
        choice = find_cleaning_pattern(strokes, params)
    spacing = neighbour_spacing(dirs.centrelines, params.min_repetition_spacing)
    same_strip = dirs.same_strip or spacing < params.min_repetition_spacing
    if same_strip:  # a placeholder > 0: synthesis spaces by the tool's footprint
        spacing = max(abs(spacing), params.min_repetition_spacing, MIN_PLACEHOLDER_SPACING)
    # first contact sample of the first stroke (touches dropped before it do not count)
    r0 = seg.repetitions[0][0]
    first_contact = r0 + int(np.flatnonzero(seg.contact[r0:])[0])
    parameters = params.to_dict()
    parameters["alternating"] = dirs.alternating
    pattern = CleaningPattern(
        tool_class=choice.tool_class,
        application_axis=dirs.application_axis,
        application_sign=dirs.application_sign,
        repetition_axis=dirs.repetition_axis,
        repetition_sign=dirs.repetition_sign,
        repetitions=seg.strokes,
        repetition_spacing=spacing,
        points=np.round(choice.points, JSON_DECIMALS),
        training_surface=surface,
        start=tuple(float(v) for v in seg.points[first_contact, :2]),
        parameters=parameters,
        diagnostics=_diagnostics(seg, dirs, choice, est, shape, force, outliers),
        spacing_source="tool" if same_strip else "demonstration",
    )
    return ExtractionResult(
        pattern=pattern,
        surface=surface,
        segmentation=seg,
        directions=dirs,
        candidates=list(choice.candidates),
        estimate=est,
    )
