"""Application and repetition directions (paper Sec. III-D, second half, and Sec. V).

Notation: x, y are training-surface coordinates [m]; t is time [s]. The
*stroke frame* has unit vectors ``e_a`` (along the strokes, pointing in the
direction of progress of the first stroke) and ``e_r`` (across them, pointing
in the direction in which strokes follow). Stroke-frame coordinates are
``a = xy @ e_a`` and ``r = xy @ e_r``.

The paper fits a line to each application (position against time) and names
the axis with the larger absolute slope the application axis. Sec. V suggests
PCA for strokes that are not axis-parallel: the principal axis of the contact
points (each stroke centred on its own mean) gives the stroke angle, and the
stroke frame is that of the surface rotated by it.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from .errors import DemonstrationRejected
from .params import ExtractionParams
from .segmentation import Segmentation

_AXES = ("x", "y")


@dataclass(frozen=True)
class Directions:
    """Direction assignment of a demonstration.

    Attributes:
        application_axis, repetition_axis: ``"x"`` or ``"y"`` of the surface frame.
        application_sign: +1 / -1, progress direction of the first (or most) strokes.
        repetition_sign: +1 / -1, direction in which successive strokes follow.
        slopes: per-stroke line-fit slopes (dx/dt, dy/dt), shape (K, 2) [m/s].
        stroke_signs: per-stroke direction along e_a, +1 or -1, shape (K,).
        alternating: successive strokes go in opposite directions (boustrophedon).
        pca_angle: angle of the strokes' principal axis from surface x, in
            (-pi/2, pi/2] [rad].
        off_axis_angle: angle between that axis and the nearest surface axis [rad].
        rotation: stroke-frame rotation applied, from the surface axes [rad]
            (0 when PCA is disabled).
        e_a, e_r: stroke-frame unit vectors in the surface plane, shape (2,).
        centrelines: per-stroke centre r [m] (midrange, see ``_centres``), shape (K,).
        same_strip: the strokes are shifted by less than ``min_repetition_spacing``
            (median): they wipe one strip, and the spacing must come from the tool.
    """

    application_axis: str
    application_sign: int
    repetition_axis: str
    repetition_sign: int
    slopes: np.ndarray
    stroke_signs: np.ndarray
    alternating: bool
    pca_angle: float
    off_axis_angle: float
    rotation: float
    e_a: np.ndarray
    e_r: np.ndarray
    centrelines: np.ndarray
    same_strip: bool = False

    def to_stroke(self, xy: np.ndarray) -> np.ndarray:
        """Surface-frame (x, y), shape (N, 2) [m] -> stroke-frame (a, r), shape (N, 2) [m]."""
        return np.asarray(xy, dtype=float) @ np.column_stack([self.e_a, self.e_r])


def line_slopes(seg: Segmentation) -> np.ndarray:
    """Least-squares slope of x(t) and y(t) of every application, shape (K, 2) [m/s]."""
    out = np.empty((seg.strokes, 2))
    for k, (a0, a1) in enumerate(seg.applications):
        tt = seg.t[a0:a1] - seg.t[a0]
        out[k] = np.polyfit(tt, seg.points[a0:a1, :2], 1)[0]
    return out


def principal_angle(seg: Segmentation) -> float:
    """Angle from surface x of the principal axis of the contact points [rad], in (-pi/2, pi/2].

    Each application is centred on its own time-weighted mean, so the spread
    between strokes does not count; samples are weighted by their time step,
    so irregular sampling does not bias the axis.
    """
    cov = np.zeros((2, 2))
    for a0, a1 in seg.applications:
        xy = seg.points[a0:a1, :2]
        w = np.gradient(seg.t[a0:a1])
        d = xy - (w @ xy) / w.sum()
        cov += (d * w[:, None]).T @ d
    vals, vecs = np.linalg.eigh(cov)
    u = vecs[:, int(np.argmax(vals))]
    angle = math.atan2(u[1], u[0])
    if angle <= -math.pi / 2:
        angle += math.pi
    elif angle > math.pi / 2:
        angle -= math.pi
    return angle


def _signs_majority(signs: np.ndarray) -> int:
    """Majority sign of +-1 values; a tie goes to the first."""
    total = int(np.sum(signs))
    return int(signs[0]) if total == 0 else (1 if total > 0 else -1)


def find_directions(seg: Segmentation, params: ExtractionParams) -> Directions:
    """Assign application / repetition axes and signs to a segmented demonstration.

    Raises:
        DemonstrationRejected: ``strokes_off_axis`` when PCA is disabled and the
            strokes are more than ``max_axis_angle`` off the surface axes.
    """
    slopes = line_slopes(seg)
    pca = principal_angle(seg)
    # distance of the principal axis from the nearest surface axis (x at 0, y at +-pi/2)
    off_axis = min(abs(pca), math.pi / 2 - abs(pca))
    if params.use_pca:
        # nearest axis by the principal axis; rotate the surface frame by the remaining angle
        app_index = 0 if abs(pca) <= math.pi / 4 else 1
        rotation = pca if app_index == 0 else pca - math.copysign(math.pi / 2, pca)
    else:
        if off_axis > params.max_axis_angle:
            raise DemonstrationRejected(
                "strokes_off_axis",
                f"strokes are {math.degrees(off_axis):.0f}° off the surface axes "
                f"(at most {math.degrees(params.max_axis_angle):.0f}° without PCA)",
                advice="make strokes parallel to a surface edge, or enable PCA (use_pca)",
            )
        # the paper: the axis with the larger absolute line-fit slope
        app_index = int(np.argmax(np.sum(np.abs(slopes), axis=0)))
        rotation = 0.0
    c, s = math.cos(rotation), math.sin(rotation)
    ex, ey = np.array([c, s]), np.array([-s, c])
    u_app, u_rep = (ex, ey) if app_index == 0 else (ey, ex)

    signs = np.where(slopes @ u_app >= 0.0, 1, -1)
    alternating = bool(len(signs) >= 2 and np.all(signs[1:] == -signs[:-1]))
    app_sign = int(signs[0]) if alternating else _signs_majority(signs)
    stroke_signs = signs * app_sign

    centres = _centres(seg, u_rep, params.centreline_percentile)
    step = float(np.median(np.diff(centres)))
    # strokes over the same strip: legitimate, the spacing comes from the tool's footprint
    same_strip = neighbour_spacing(centres, params.min_repetition_spacing) == 0.0
    rep_sign = 1 if step >= 0 or same_strip else -1  # the order of the repetitions
    return Directions(
        application_axis=_AXES[app_index],
        application_sign=app_sign,
        repetition_axis=_AXES[1 - app_index],
        repetition_sign=rep_sign,
        slopes=slopes,
        stroke_signs=stroke_signs,
        alternating=alternating,
        pca_angle=pca,
        off_axis_angle=off_axis,
        rotation=rotation,
        e_a=app_sign * u_app,
        e_r=rep_sign * u_rep,
        centrelines=centres * rep_sign,
        same_strip=same_strip,
    )


#: Largest ratio of the gaps between strips for them to be evenly spaced [-]: with more
#: than half the strokes on one strip, uneven others are strays (one stroke 12 cm aside,
#: another 5 mm aside) rather than the strips of a raster.
STRAY_GAP_RATIO = 2.0


def neighbour_spacing(centres: np.ndarray, same: float) -> float:
    """Median distance between neighbouring strips [m], in space, not time.

    The strokes' centrelines, sorted, fall into strips: runs whose neighbours are within
    ``same`` [m] (an area wiped twice or three times). The spacing is the median distance
    between the strips' mean centrelines: strips wiped out of order (0, 3, 1, 4, 2, 5)
    are still 1 strip apart, where consecutive strokes in time are 2-3 apart. 0 (one
    strip) when more than half of the strokes wipe one strip and the others are strays:
    one other strip, or strips not evenly spaced (gaps more than ``STRAY_GAP_RATIO``
    apart); and with fewer than two strokes. So a first strip wiped three times beside two
    more 4 cm apart is 4 cm apart, while 3 strokes on one strip and 2 on another count as
    one strip with strays.
    """
    c = np.sort(np.asarray(centres, dtype=float))
    if len(c) < 2:
        return 0.0
    starts = np.flatnonzero(np.concatenate([[True], np.diff(c) >= same]))
    if len(starts) < 2:
        return 0.0
    sizes = np.diff(np.append(starts, len(c)))
    gaps = np.diff(np.add.reduceat(c, starts) / sizes)
    uneven = len(gaps) == 1 or gaps.max() > STRAY_GAP_RATIO * gaps.min()
    if sizes.max() > 0.5 * len(c) and uneven:
        return 0.0  # one strip wiped again and again, and strays (no even spacing)
    return float(np.median(gaps))


def _centres(seg: Segmentation, e_r: np.ndarray, percentile: float) -> np.ndarray:
    """Per-stroke centreline along e_r [m]: the midpoint of its percentile range.

    A midrange, not a mean: a stroke trimmed mid-loop has a biased mean r, but its
    ``percentile`` and ``100 - percentile`` levels still straddle the centre.
    """
    out = []
    for a0, a1 in seg.applications:
        lo, hi = np.percentile(seg.points[a0:a1, :2] @ e_r, [percentile, 100.0 - percentile])
        out.append(0.5 * (lo + hi))
    return np.array(out)


def refine(dirs: Directions, seg: Segmentation, phi: float, params: ExtractionParams) -> Directions:
    """Turn the stroke frame by ``phi`` [rad] from e_a toward e_r.

    Used to remove the drift that a periodic pattern (loops, zigzag) leaves in
    the principal axis of a short stroke: ``phi = atan(dr / da)`` over whole cycles.
    """
    c, s = math.cos(phi), math.sin(phi)
    e_a = c * dirs.e_a + s * dirs.e_r
    e_r = -s * dirs.e_a + c * dirs.e_r
    axis = np.array([1.0, 0.0]) if dirs.application_axis == "x" else np.array([0.0, 1.0])
    u = dirs.application_sign * e_a
    rotation = math.atan2(axis[0] * u[1] - axis[1] * u[0], float(axis @ u))
    return dataclasses.replace(
        dirs,
        e_a=e_a,
        e_r=e_r,
        rotation=rotation,
        centrelines=_centres(seg, e_r, params.centreline_percentile),
    )
