"""Trajectory synthesis (paper Sec. III-F): tile a cleaning pattern over a target surface.

Notation: ``a`` is the coordinate along the application direction and ``r`` along the
repetition direction, as in :mod:`extraction.pattern`; ``rho`` is a stroke's offset
along the repetition direction from the target's starting edge. Axes and signs follow
the pattern: its ``application_axis`` (``"x"`` or ``"y"`` of the training surface) is
the same-named axis of the target, and a sign of -1 means progress from the high to the
low coordinate. The signs therefore fix the starting corner, as in the demonstration
(whose first contact, ``pattern.start``, lies at that corner).

Choices (each documented where it is made):

* **Repeats:** whole repeats only. The number of repeats per stroke is the one that needs
  the least relative stretch or squeeze, and the pattern is scaled along ``a`` by
  ``scale_application`` (close to 1 for many repeats) so that the repeats exactly span the
  target's application length less the edge margins. A target shorter than
  ``min_scale`` times the pattern's extent raises :class:`~planner.errors.Infeasible`.
* **Strokes:** the paper's ratio rule ``round(repetitions * target_r / training_r)``; then,
  beyond the paper, strokes are added while the spacing exceeds the *covered band* of one
  stroke less ``stroke_overlap``. The band is measured by sweeping the tool's footprint
  (width across ``a``, depth along it) over three repeats of the pattern and keeping the
  rows that are fully covered: this is ``r extent + tool width`` for a dense pattern and
  narrower for a sparse zigzag whose triangles that rule would leave uncovered. Without a
  tool width, the band is the pattern's ``repetition_spacing``, centred on its r range.
* **Bounds:** every contact point is inside the target by ``edge_margin``: the first and
  last strokes' bands reach the edges where the pattern's r extent allows, and are
  clamped inward where it does not. A pattern wider (in r) than the target is scaled
  down along r, again no further than ``min_scale``.
* **Direction:** uni-directional tools only move forward in contact: the pattern's ``a``
  is made monotone (cumulative maximum) and every stroke runs in the application
  direction. Omni-directional tools alternate stroke directions (boustrophedon, the stroke
  traversed backwards) when the pattern says ``"alternating": true`` in its parameters or
  diagnostics. The contact frame keeps one orientation throughout (z the target normal,
  x the application direction), so the wrist never turns between strokes.
* **Contact height:** contact points lie on the surface (z = 0); the pattern's z (residual
  hand motion along the normal) is dropped.
* **Spacing from the tool** (``spacing_source: "tool"``: the demonstration wiped one strip,
  or scrubbed in place): the ratio rule has no measured spacing to scale, so strokes come
  from gap filling alone (the footprint's covered band); a tool width is required.
* **In place** (``in_place: true``, one period of scrubbing without net progress): each
  period is advanced along ``a`` by the tool's footprint depth (half the period's ``a``
  extent without a depth), so the repeats scrub spot after spot along the stroke.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from extraction import CleaningPattern, Surface
from extraction.numbers import finite_real
from extraction.plain import plain

from .coverage import GEOMETRY_EPS, RasterGrid, sweep_raster
from .errors import Infeasible, InvalidConfig
from .path import SurfacePath
from .validation import require_positive

_AXIS_INDEX = {"x": 0, "y": 1}
#: Repeats of the pattern swept when measuring one stroke's covered band: the middle one
#: sees neighbours on both sides, as every inner repeat of a real stroke does.
BAND_REPEATS = 3
#: Step per period of an in-place pattern without a tool depth, as a part of the period's
#: a extent [-]: neighbouring spots then overlap by half.
IN_PLACE_STEP_FRACTION = 0.5
#: A stroke-count ratio within this of an integer counts as that integer [-], so that
#: round-off never adds a stroke to a spacing that fits exactly.
COUNT_ROUNDOFF = 1e-9
#: Most cells of the raster that measures one stroke's covered band [-]: 10x the 0.5 m x
#: 0.2 m band of a large pattern at the default 1 mm (1e6 cells, 1 MB of booleans).
MAX_BAND_CELLS = 10_000_000
#: Largest ``smoothing`` accepted [m]: a Gaussian of 10 cm would erase any demonstrated
#: pattern (loops are 2-5 cm), and its kernel grows with it (4 sigma each side).
MAX_SMOOTHING = 0.1
#: Intermediate samplings (the fine re-sampling of the pattern, its repeats before the
#: re-sampling by ``resample_step``) may hold this many times ``max_waypoints`` points [-]:
#: they are 5x finer than the output, and 20 x 100 000 points are 32 MB.
INTERMEDIATE_FACTOR = 20.0
#: Largest ``max_waypoints`` accepted [-]: 10x the default; its intermediate samplings
#: (INTERMEDIATE_FACTOR) are then 320 MB, and its planning state about 1 GB.
MAX_WAYPOINTS_LIMIT = 1_000_000


@dataclass(frozen=True)
class TilingParams:
    """Parameters of :func:`synthesize`.

    Attributes:
        lift_height: height above the surface of the points before and after each
            stroke [m]; 5 cm clears crumbs and the tool's own compliance.
        edge_margin: how far inside the edges every contact point stays [m] (0 allows
            the edge itself); 2 mm keeps round-off in the world <-> surface transforms
            from putting a point outside.
        resample_step: spacing of the output waypoints along the path [m]; the pattern is
            re-sampled by arc length. 5 mm is well below any tool's footprint.
        smoothing: standard deviation of the Gaussian that smooths the re-sampled stroke
            along its arc length [m] (0 disables; at most MAX_SMOOTHING, 0.1 m). A demonstrated pattern carries hand
            tremor and sensor noise: kinks of 30-50 degrees within one 5 mm step, which
            the arm would have to stop at. 5 mm removes them while changing a 25 mm loop's
            radius by about 0.5 mm; being a convex combination of the path's own points,
            the smoothed path stays inside the target and keeps a monotone application
            coordinate (a) monotone.
        straighten_unidirectional: replay a uni-directional pattern as the straight line
            along a that it is (the paper: "their motion is restricted to a straight
            line"); its demonstrated cross-stroke motion, under the classification's 2 cm,
            is tremor, and following it cost the sweeper 2.5x its stroke time.
        fill_gaps: add strokes where the paper's ratio rule would leave uncovered strips.
        stroke_overlap: by how much adjacent strokes' covered bands must overlap when
            filling gaps [m]; one raster cell of the default score, so that tracking error
            leaves no strip.
        min_scale: the smallest scale of the pattern (along a or r) accepted to fit a
            small target [-]; below half size the demonstrated motion is no longer itself.
        measure_band: measure the covered band by sweeping the footprint (see the module
            docstring); False uses the pattern's r extent + tool width.
        band_resolution: raster cell of that measurement [m].
        band_fill: a row of the band raster counts as covered when at least this fraction
            of it is [-]; 1 % absorbs the raster's own edge effects.
        min_band_fraction: a measured band narrower than this fraction of the tool width
            means the pattern leaves holes whatever the spacing (a sparse zigzag of a
            zero-depth tool); strokes are then spaced as for a straight stroke, by the
            tool width, rather than in their hundreds [-].
        max_waypoints: most waypoints a tiling may make, counted before anything is
            allocated [-]; more is refused (exit 2) with the count. 100 000 is ~17x the
            5810 of the sponge on a 0.45 x 0.3 m table (a 2 x 1 m table at 5 mm has ~10 000)
            and about 100 MB of planning state; 1e9 repetitions or a 45 m surface exceed it.
            At most ``MAX_WAYPOINTS_LIMIT`` (1 000 000), so that a raised limit still
            bounds the memory a tiling may take.
    """

    lift_height: float = 0.05
    edge_margin: float = 0.002
    resample_step: float = 0.005
    smoothing: float = 0.005
    straighten_unidirectional: bool = True
    fill_gaps: bool = True
    stroke_overlap: float = 0.002
    min_scale: float = 0.5
    measure_band: bool = True
    band_resolution: float = 0.001
    band_fill: float = 0.99
    min_band_fraction: float = 0.5
    max_waypoints: int = 100_000

    def __post_init__(self) -> None:
        require_positive(
            self,
            ("lift_height", "resample_step", "band_resolution"),
            field_prefix="tiling.",
            message="must be > 0 [m], got {v}",
        )
        require_positive(
            self,
            ("edge_margin", "stroke_overlap", "smoothing"),
            field_prefix="tiling.",
            message="must be >= 0 [m], got {v}",
            allow_zero=True,
        )
        if self.smoothing > MAX_SMOOTHING:
            raise InvalidConfig(
                f"must be <= {MAX_SMOOTHING} m (MAX_SMOOTHING), got {self.smoothing}",
                field="tiling.smoothing",
            )
        if isinstance(self.max_waypoints, bool) or not (
            isinstance(self.max_waypoints, int) and 1 <= self.max_waypoints <= MAX_WAYPOINTS_LIMIT
        ):
            raise InvalidConfig(
                f"must be an integer in [1, {MAX_WAYPOINTS_LIMIT}] (MAX_WAYPOINTS_LIMIT), "
                f"got {plain(self.max_waypoints)}",
                field="tiling.max_waypoints",
            )
        for name in ("min_scale", "band_fill", "min_band_fraction"):
            v = getattr(self, name)
            if not 0.0 < v <= 1.0:
                raise InvalidConfig(f"must be in (0, 1], got {v}", field=f"tiling.{name}")


@dataclass(frozen=True)
class TilingSummary:
    """How a pattern is tiled onto a target (for reports and the CLI).

    Attributes:
        application_axis, application_sign, repetition_axis, repetition_sign: as in the
            pattern, now axes of the target.
        start_corner: target-frame (x, y) of the starting corner [m].
        repeats_per_stroke: whole repeats of the pattern in one stroke.
        scale_application: scale of the pattern along a [-].
        scale_repetition: scale of the pattern along r [-] (1 unless it was too wide).
        strokes_ratio: strokes by the paper's ratio rule.
        strokes: strokes after gap filling.
        spacing: distance between adjacent strokes [m] (0 for one stroke).
        band: covered band of one stroke, (low, high) relative to the pattern's r [m].
        offsets: each stroke's rho, its offset from the starting edge [m].
        alternating: True when stroke directions alternate.
    """

    application_axis: str
    application_sign: int
    repetition_axis: str
    repetition_sign: int
    start_corner: tuple[float, float]
    repeats_per_stroke: int
    scale_application: float
    scale_repetition: float
    strokes_ratio: int
    strokes: int
    spacing: float
    band: tuple[float, float]
    offsets: tuple[float, ...]
    alternating: bool

    @property
    def band_width(self) -> float:
        """Width of one stroke's covered band [m]."""
        return self.band[1] - self.band[0]


#: Spacing of the fine re-sampling on which the pattern is smoothed, as a fraction of
#: ``TilingParams.resample_step`` [-]: fine enough to keep a demonstration's own samples.
FINE_STEP_FRACTION = 0.2


def _require_count(count: float, what: str, params: TilingParams, factor: float = 1.0) -> None:
    """Refuse, before allocating, a tiling that would make more than ``max_waypoints``
    (``factor`` x that for intermediate, finer samplings)."""
    limit = params.max_waypoints
    if not count <= factor * limit:  # also NaN
        if factor == 1.0:
            said = f"{_count(count)} waypoints, more than max_waypoints = {limit}"
        else:  # name the user's limit, not only the internal multiple of it
            said = (
                f"{_count(count)} intermediate points, more than the {_count(factor * limit)} "
                f"({factor:g} per waypoint, INTERMEDIATE_FACTOR) that max_waypoints = {limit}"
            )
        raise InvalidConfig(
            f"{what} would make {said} allows: a smaller surface, a coarser resample_step "
            "or fewer repetitions",
            field="tiling.max_waypoints",
        )


def _count(n: float) -> str:
    """A count in a message: whole below 1e7, else 3 significant digits (1e+09)."""
    return f"{n:.0f}" if n < 1e7 else f"{n:.3g}"


def _arc_length(points: np.ndarray) -> float:
    """Length of the polyline ``points``, shape (M, k) [m]."""
    return float(np.sum(np.linalg.norm(np.diff(points, axis=0), axis=1)))


def _pattern_ar(
    pattern: CleaningPattern, params: TilingParams, tool_depth: float | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """The pattern's (a, r) relative to its first point, smoothed; a monotone for uni tools.

    An in-place pattern is advanced linearly over its period by the step of the module
    docstring, so that it progresses like any other pattern.

    The demonstrated points are re-sampled finely by arc length and smoothed with the
    ``smoothing`` Gaussian, so sensor noise and tremor (sub-millimetre wiggles between
    samples) do not become curvature the arm would have to follow.
    """
    a = pattern.points[:, 0] - pattern.points[0, 0]
    r = pattern.points[:, 1] - pattern.points[0, 1]
    if pattern.in_place:
        step = tool_depth if tool_depth else IN_PLACE_STEP_FRACTION * float(np.ptp(a))
        a = a - a[-1] * np.linspace(0.0, 1.0, len(a)) + step * np.linspace(0.0, 1.0, len(a))
    if params.smoothing > 0:
        fine = params.resample_step * FINE_STEP_FRACTION
        _require_count(
            _arc_length(np.column_stack([a, r])) / fine,
            "the pattern's fine re-sampling",
            params,
            INTERMEDIATE_FACTOR,
        )
        pts = _smooth(_resample(np.column_stack([a, r]), fine), params.smoothing, fine)
        a, r = pts[:, 0] - pts[0, 0], pts[:, 1] - pts[0, 1]
    if pattern.tool_class == "unidirectional":
        a = np.maximum.accumulate(a)
        if params.straighten_unidirectional:
            r = np.zeros_like(r)
    return a, r


def _repeat(a: np.ndarray, r: np.ndarray, n: int, scale: float, start: float) -> np.ndarray:
    """n repeats of (a, r) end to end, a scaled and shifted so its minimum is at start."""
    period = a[-1] - a[0]
    aa = np.concatenate([a + k * period for k in range(n)])
    rr = np.tile(r, n)
    pts = np.column_stack([start + scale * (aa - a.min()), rr])
    keep = np.concatenate([[True], np.any(np.abs(np.diff(pts, axis=0)) > GEOMETRY_EPS, axis=1)])
    return pts[keep]


def _resample(pts: np.ndarray, step: float) -> np.ndarray:
    """The polyline pts, shape (M, 2), re-sampled at equal arc length <= step."""
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    n = max(2, math.ceil(s[-1] / step) + 1)
    si = np.linspace(0.0, s[-1], n)
    return np.column_stack([np.interp(si, s, pts[:, 0]), np.interp(si, s, pts[:, 1])])


def _smooth(pts: np.ndarray, sigma: float, step: float) -> np.ndarray:
    """Gaussian smoothing, standard deviation sigma [m], of a polyline sampled every step [m]."""
    if sigma <= 0 or len(pts) < 3:
        return pts
    from scipy.ndimage import gaussian_filter1d

    # odd reflection about the end points keeps them (and straight ends) exactly where
    # they were; the result is clipped to the original extent so it stays inside
    pad = min(len(pts) - 1, math.ceil(4.0 * sigma / step))
    ext = np.pad(pts, ((pad, pad), (0, 0)), mode="reflect", reflect_type="odd")
    out = gaussian_filter1d(ext, sigma / step, axis=0, mode="nearest")[pad : pad + len(pts)]
    return np.clip(out, pts.min(axis=0), pts.max(axis=0))


def _measured_band(
    a: np.ndarray,
    r: np.ndarray,
    scale_a: float,
    width: float,
    depth: float,
    directional: bool,
    params: TilingParams,
) -> tuple[float, float] | None:
    """(low, high) r of the rows fully swept along the middle of BAND_REPEATS repeats."""
    step = params.resample_step
    pts = _smooth(
        _resample(_repeat(a, r, BAND_REPEATS, scale_a, 0.0), step), params.smoothing, step
    )
    period = scale_a * (a[-1] - a[0])
    a0 = scale_a * (a[0] - a.min()) + period * (BAND_REPEATS // 2)
    res = params.band_resolution
    r_lo = float(r.min()) - 0.5 * width - res
    nx = max(1, math.ceil(period / res))
    ny = math.ceil((float(np.ptp(r)) + width + 2 * res) / res)
    if nx * ny > MAX_BAND_CELLS:
        raise InvalidConfig(
            f"the band raster would have {nx * ny} cells, more than {MAX_BAND_CELLS} "
            "(MAX_BAND_CELLS): a coarser band_resolution",
            field="tiling.band_resolution",
        )
    grid = RasterGrid(a0, r_lo, period / nx, res, nx, ny)
    heading = np.tile([1.0, 0.0], (len(pts), 1))
    raster = sweep_raster(
        pts, np.ones(len(pts), bool), grid, width, depth, directional=directional, heading=heading
    )
    full = raster.mean(axis=1) >= params.band_fill
    if not full.any():
        return None
    # longest run of fully covered rows (the first such run on ties: deterministic)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], full.astype(int), [0]])))
    starts, ends = edges[::2], edges[1::2]
    k = int(np.argmax(ends - starts))
    return r_lo + (starts[k] + 0.5) * res, r_lo + (ends[k] - 0.5) * res


def _alternating(pattern: CleaningPattern) -> bool:
    flag = (
        pattern.parameters.get("alternating") is True
        or pattern.diagnostics.get("alternating") is True
    )
    return flag and pattern.tool_class == "omnidirectional"


def _plan(
    pattern: CleaningPattern,
    target: Surface,
    params: TilingParams,
    tool_width: float | None,
    tool_depth: float | None,
) -> tuple[TilingSummary, np.ndarray]:
    if tool_width is not None and not (math.isfinite(tool_width) and tool_width > 0):
        raise InvalidConfig(f"must be > 0 [m], got {tool_width}", field="tool_width")
    if tool_depth is not None and not (math.isfinite(tool_depth) and tool_depth >= 0):
        raise InvalidConfig(f"must be >= 0 [m], got {tool_depth}", field="tool_depth")
    ia, ir = _AXIS_INDEX[pattern.application_axis], _AXIS_INDEX[pattern.repetition_axis]
    length_a, length_r = target.size[ia], target.size[ir]
    m = params.edge_margin
    if pattern.spacing_source == "tool" and tool_width is None:
        raise InvalidConfig(
            "the pattern takes its stroke spacing from the tool's footprint "
            '(spacing_source "tool"): give the tool',
            field="tool_width",
        )
    a, r = _pattern_ar(pattern, params, tool_depth)
    period = float(a[-1] - a[0])
    overshoot = float(np.ptp(a)) - period  # extent of one pattern beyond its net progress
    usable_a, usable_r = length_a - 2 * m, length_r - 2 * m
    if min(usable_a, usable_r) <= 0:
        raise Infeasible(f"target {target.size} m leaves no room inside its {m} m edge margins")
    # whole repeats: of the counts just below and above a fit, the one needing the least
    # relative stretch or squeeze (|log scale|) of those within min_scale, then scale
    # along a to fit exactly
    fit = (usable_a - overshoot) / period
    candidates = sorted({max(1, math.floor(fit)), max(1, math.ceil(fit))})
    _require_count(
        candidates[-1] * len(a),
        f"{candidates[-1]} repeats of the pattern",
        params,
        INTERMEDIATE_FACTOR,
    )

    def scale_of(n: int) -> float:
        return usable_a / (n * period + overshoot)

    # a count squeezing the pattern under min_scale is no candidate when another fits
    allowed = [n for n in candidates if scale_of(n) >= params.min_scale] or candidates
    repeats = min(allowed, key=lambda n: abs(math.log(scale_of(n))))
    scale_a = scale_of(repeats)
    if scale_a < params.min_scale:
        need = params.min_scale * (period + overshoot) + 2 * m
        raise Infeasible(
            f"target is {length_a:.3f} m along its {pattern.application_axis} axis (the "
            f"application axis); one pattern needs at least {need:.3f} m (min_scale "
            f"{params.min_scale} of its {period + overshoot:.3f} m extent plus 2 x {m} m edge "
            "margin)"
        )
    extent_r = float(np.ptp(r))
    scale_r = 1.0 if extent_r <= usable_r else usable_r / extent_r
    if scale_r < params.min_scale:
        raise Infeasible(
            f"target is {length_r:.3f} m along its {pattern.repetition_axis} axis (the repetition "
            f"axis); the pattern's {extent_r:.3f} m cross-stroke extent needs at least "
            f"{params.min_scale * extent_r + 2 * m:.3f} m (min_scale {params.min_scale})"
        )
    r = scale_r * r
    r_min, r_max = float(r.min()), float(r.max())
    step = params.resample_step
    arc = _arc_length(np.column_stack([a, r]))
    _require_count(repeats * arc * scale_a / step, f"one stroke of {repeats} repeats", params)
    stroke = _smooth(_resample(_repeat(a, r, repeats, scale_a, m), step), params.smoothing, step)
    stroke[:, 0] = np.clip(stroke[:, 0], m, length_a - m)

    # covered band of one stroke, relative to the pattern's r
    band: tuple[float, float]
    if tool_width is None:
        mid = 0.5 * (r_min + r_max)
        band = (mid - 0.5 * pattern.repetition_spacing, mid + 0.5 * pattern.repetition_spacing)
    else:
        band = (r_min - 0.5 * tool_width, r_max + 0.5 * tool_width)
        if params.measure_band:
            depth = 0.0 if tool_depth is None else tool_depth
            directional = pattern.tool_class == "unidirectional"
            measured = _measured_band(a, r, scale_a, tool_width, depth, directional, params)
            if (
                measured is None
                or measured[1] - measured[0] < params.min_band_fraction * tool_width
            ):
                # the pattern leaves holes whatever the spacing: space the strokes as for a
                # straight stroke (the tool width about the pattern's r centre)
                mid = 0.5 * (r_min + r_max)
                measured = (mid - 0.5 * tool_width, mid + 0.5 * tool_width)
            band = measured

    # stroke offsets: first and last bands at the edges, clamped to keep contact inside
    lo_ok, hi_ok = m - r_min, length_r - m - r_max
    first = float(np.clip(-band[0], lo_ok, hi_ok))
    last = float(np.clip(length_r - band[1], lo_ok, hi_ok))
    first, last = min(first, last), max(first, last)  # band wider than the target: spread
    span = last - first
    train_r = pattern.training_surface.size[_AXIS_INDEX[pattern.repetition_axis]]
    n_ratio = max(1, round(pattern.repetitions * length_r / train_r))
    if pattern.spacing_source == "tool":
        n_ratio = 1  # no measured spacing to scale: gap filling places the strokes
    n = n_ratio
    if params.fill_gaps and span > GEOMETRY_EPS:
        pitch = (band[1] - band[0]) - params.stroke_overlap
        if pitch <= GEOMETRY_EPS:
            raise Infeasible(
                f"one stroke's covered band ({band[1] - band[0]:.4f} m) is no wider than the "
                f"required overlap ({params.stroke_overlap} m): the strips cannot be filled"
            )
        n = max(n, math.ceil(span / pitch - COUNT_ROUNDOFF) + 1)
    _require_count(n * (len(stroke) + 2), f"{n} strokes of {len(stroke)} waypoints", params)
    offsets = np.linspace(first, last, n) if n > 1 else np.array([first])
    corner = [0.0, 0.0]
    corner[ia] = 0.0 if pattern.application_sign > 0 else length_a
    corner[ir] = 0.0 if pattern.repetition_sign > 0 else length_r
    summary = TilingSummary(
        application_axis=pattern.application_axis,
        application_sign=pattern.application_sign,
        repetition_axis=pattern.repetition_axis,
        repetition_sign=pattern.repetition_sign,
        start_corner=(corner[0], corner[1]),
        repeats_per_stroke=int(repeats),
        scale_application=float(scale_a),
        scale_repetition=float(scale_r),
        strokes_ratio=int(n_ratio),
        strokes=int(n),
        spacing=float(span / (n - 1)) if n > 1 else 0.0,
        band=(float(band[0]), float(band[1])),
        offsets=tuple(float(o) for o in offsets),
        alternating=_alternating(pattern),
    )
    return summary, stroke


def tiling_plan(
    pattern: CleaningPattern,
    target: Surface,
    params: TilingParams = TilingParams(),
    tool_width: float | None = None,
    *,
    tool_depth: float | None = None,
) -> TilingSummary:
    """The counts, scales and offsets :func:`synthesize` uses (see its arguments)."""
    return _plan(pattern, target, params, tool_width, tool_depth)[0]


def contact_orientation(pattern: CleaningPattern, target: Surface) -> np.ndarray:
    """The contact frame on the target, quaternion (x, y, z, w) with w >= 0, shape (4,).

    z is the target normal, x the application direction, y = z x x.
    """
    rot = target.rotation
    x = pattern.application_sign * rot[:, _AXIS_INDEX[pattern.application_axis]]
    z = rot[:, 2]
    q = Rotation.from_matrix(np.column_stack([x, np.cross(z, x), z])).as_quat(canonical=True)
    return q / np.linalg.norm(q)


def _require_synthesis_types(pattern, target, params, tool_width, tool_depth) -> None:
    """:class:`InvalidConfig` naming the first argument of :func:`synthesize` of the wrong
    type (a file name where a loaded pattern or surface belongs, a mapping for the params,
    a string width), before anything uses it."""
    for name, value, kind, advice in (
        ("pattern", pattern, CleaningPattern, "load_pattern(path)"),
        ("target", target, Surface, "load_surface(path)"),
        ("params", params, TilingParams, "TilingParams(...)"),
    ):
        if not isinstance(value, kind):
            raise InvalidConfig(
                f"expected a {kind.__name__} ({advice}), got {type(value).__name__}",
                field=name,
            )
    for name, value in (("tool_width", tool_width), ("tool_depth", tool_depth)):
        if value is not None and finite_real(value) is None:
            raise InvalidConfig(f"expected a length [m] or None, got {value!r}", field=name)


def synthesize(
    pattern: CleaningPattern,
    target: Surface,
    params: TilingParams = TilingParams(),
    tool_width: float | None = None,
    *,
    tool_depth: float | None = None,
) -> SurfacePath:
    """Tile ``pattern`` over ``target`` (paper Sec. III-F with the module's choices).

    Args:
        pattern: the cleaning pattern (from :mod:`extraction`).
        target: the surface to clean.
        params: tiling parameters.
        tool_width: the tool's footprint across the working direction [m], or ``None``
            to space strokes by the pattern's ``repetition_spacing``.
        tool_depth: the footprint along the working direction [m], used to measure the
            covered band; ``None`` takes 0 (conservative).

    Returns:
        the path in the world: per stroke, a lift point ``lift_height`` above its first
        contact point, its contact points (``contact`` True, ``stroke`` its index), and a
        lift point above its last contact point (lift points: ``contact`` False,
        ``stroke`` -1). Every waypoint has the orientation of :func:`contact_orientation`.

    Raises:
        Infeasible: the target is too small for the pattern (see ``min_scale``).
        InvalidConfig: a bad tool width or depth.
    """
    _require_synthesis_types(pattern, target, params, tool_width, tool_depth)
    summary, stroke = _plan(pattern, target, params, tool_width, tool_depth)
    ia, ir = _AXIS_INDEX[pattern.application_axis], _AXIS_INDEX[pattern.repetition_axis]
    length_a, length_r = target.size[ia], target.size[ir]
    blocks, contact, ids = [], [], []
    for k, rho in enumerate(summary.offsets):
        pts = stroke[::-1] if summary.alternating and k % 2 == 1 else stroke
        local = np.zeros((len(pts) + 2, 3))
        along = pts[:, 0] if pattern.application_sign > 0 else length_a - pts[:, 0]
        across = rho + pts[:, 1]
        across = across if pattern.repetition_sign > 0 else length_r - across
        local[1:-1, ia] = along
        local[1:-1, ir] = across
        local[0, :2], local[-1, :2] = local[1, :2], local[-2, :2]
        local[0, 2] = local[-1, 2] = params.lift_height
        blocks.append(local)
        contact.append(np.r_[False, np.ones(len(pts), bool), False])
        ids.append(np.r_[-1, np.full(len(pts), k), -1])
    local = np.concatenate(blocks)
    q = contact_orientation(pattern, target)
    return SurfacePath(
        position=target.to_world(local),
        orientation=np.tile(q, (len(local), 1)),
        contact=np.concatenate(contact),
        stroke=np.concatenate(ids),
        surface=target,
        tool_class=pattern.tool_class,
    )
