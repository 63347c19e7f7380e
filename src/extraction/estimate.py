"""Training-surface estimation from the demonstration itself (when no surface is given).

Notation: world positions p, shape (N, 3) [m]; n the outward unit normal; h = p @ n
the height along it. The method:

1. Contact plane (RANSAC; any orientation: a table, a slope or a whiteboard): planes
   through three samples drawn with a fixed seed, each weighted by the distance it
   moves, are scored by the distance moved within ``contact_height`` of them; the best
   of ``estimate_ransac_iterations`` wins. Strokes move along the surface, so its plane
   holds the most motion; rests weigh nothing. The normal points where the
   off-surface samples are (lifts go up from the surface). Contact samples along one
   line, or in one small blob, leave the plane undetermined: it is then turned toward
   the tool's mean axis (world z without it), at the first fit and after every refit.
2. Plane: weighted least squares (SVD) through those contact samples, re-selecting
   the samples within ``contact_height`` of the plane ``estimate_refits`` times. Each
   sample weighs the distance it moves along the current plane: the tool moves along
   the surface in contact, and the ends of descents and lifts (inside the band, moving
   along the normal) would otherwise tilt the plane of a small scrubbed spot. As in
   segmentation, samples whose height changes faster than ``slope_threshold`` (entry
   and exit motion) are left out. The RMS residual is reported (``fit_rms``); a curved
   part is handled after the plane, by :mod:`extraction.surface_shape`.
3. The tool's axis (:mod:`extraction.tool_axis`; the contact frame's z: the surface
   normal while the tool is applied). Steps 1-2 run twice: on positions alone, and
   with a part ``estimate_axis_weight`` of each sample's RANSAC score asking its tool
   axis to agree with the plane's normal (the vertical plane through one scrubbed spot
   holds its descents and lifts too, and may hold more motion than the table, but the
   tool was held upright). The second plane is taken when the axes agree with it
   (motion-weighted median ``|n . axis|`` at least ``AXIS_AGREEMENT``, cos 30 deg), it
   holds at least ``AXIS_MIN_HELD`` of the motion the first holds, and it is more level
   (``|n_z|`` larger by ``AXIS_LEVEL_GAIN``): what positions cannot settle is a vertical
   plane through the descents and lifts, which gravity makes vertical, so the axes may
   turn a plane toward level, never away from it, and a recording whose frame breaks
   the convention (a flange frame whose z lies along the surface) cannot turn a table
   into a wall. Otherwise the positions decide. No orientation, a constant one (a
   placeholder column) or ``estimate_axis_weight`` 0: positions alone.
4. Extents: the minimum-area rectangle around the contact samples projected on
   the plane (rotating calipers on the convex hull). Its edge closest to world
   x gives the surface x axis (so yaw is within +-45 deg of world x), and its
   corner with the smallest coordinates is the origin (on a wall, |normal z| under
   ``WALL_NORMAL_Z``, the x axis is the horizontal one). The rectangle bounds the
   tool's contact points, not the table edges.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from .errors import DemonstrationRejected
from .params import ExtractionParams
from .segmentation import window_slope
from .surface import Surface
from .tool_axis import (
    AXIS_AGREEMENT,
    AXIS_LEVEL_GAIN,
    AXIS_MIN_HELD,
    axis_agreement,
    measured_axes,
    principal_axis,
)

#: Seed of the RANSAC draws (fixed: the same demonstration gives the same surface).
ESTIMATE_SEED = 20260
#: At most this many samples are scored per RANSAC plane (every k-th sample) [-].
ESTIMATE_MAX_POINTS = 800
#: Contact samples whose second in-plane spread is under this part of the first lie
#: along a line: the plane is then turned toward the tool's axis or world z [-].
LINE_SPREAD_RATIO = 0.05
#: Contact samples whose spread off the plane is over this part of their second spread
#: in it form a blob (one small spot): the plane is then the tool's axis or world z [-].
BLOB_SPREAD_RATIO = 0.5
#: A tool axis within acos(this) of the line of contact says nothing about the plane
#: around that line: world z is used instead [-].
AXIS_LINE_MAX = 0.5
#: |normal z| under which the estimated surface is a wall: its x axis is horizontal [-].
WALL_NORMAL_Z = 0.2


@dataclass(frozen=True)
class SurfaceEstimate:
    """An estimated training surface and how well the plane fits.

    Attributes:
        surface: the estimated surface.
        normal: outward unit normal in the world frame, shape (3,).
        fit_rms: RMS distance of the contact samples from the plane [m].
        contact_samples: number of samples used for the plane.
        held_fraction: part of the demonstration's motion (path length) within
            ``contact_height`` of the estimated plane [-].
        axes_used: the tool's axes chose the plane (module docstring).
        axis_agreement: motion-weighted median |n . tool axis| over the contact samples
            of the plane the axes chose [-], or None without measured axes.
        contact_band: the ``contact_height`` the plane was fitted with [m]: narrower than
            the parameter when low lifts narrowed the contact band (the estimate is then
            made again with it, so that returns in the air do not lift the plane).
    """

    surface: Surface
    normal: np.ndarray
    fit_rms: float
    contact_samples: int
    held_fraction: float = 1.0
    axes_used: bool = False
    axis_agreement: float | None = None
    contact_band: float = 0.01

    def to_dict(self) -> dict[str, Any]:
        """JSON-able summary (floats rounded to 9 decimals)."""
        return {
            "normal": [round(float(v), 9) for v in self.normal],
            "fit_rms": round(self.fit_rms, 9),
            "size": [round(v, 9) for v in self.surface.size],
            "origin": [round(v, 9) for v in self.surface.origin],
            "yaw": round(self.surface.yaw, 9),
            "contact_samples": self.contact_samples,
            "held_fraction": round(self.held_fraction, 6),
            "axes_used": self.axes_used,
            "axis_agreement": (
                None if self.axis_agreement is None else round(self.axis_agreement, 6)
            ),
            "contact_band": round(self.contact_band, 9),
        }


def _window_velocity(t: np.ndarray, p: np.ndarray, window: float) -> np.ndarray:
    """Velocity [m/s] over a centred time window, shape (N, 3)."""
    lo = np.maximum(t - 0.5 * window, t[0])
    hi = np.minimum(t + 0.5 * window, t[-1])
    span = np.maximum(hi - lo, np.finfo(float).tiny)
    v = np.column_stack([(np.interp(hi, t, p[:, k]) - np.interp(lo, t, p[:, k])) for k in range(3)])
    return v / span[:, None]


@dataclass(frozen=True)
class _Motion:
    """Per sample: velocity over a centred window ``v`` (N, 3) [m/s], time step ``dt``
    (N,) [s] and the distance moved ``w`` = |v| dt (N,) [m] (rests weigh nothing)."""

    v: np.ndarray
    dt: np.ndarray
    w: np.ndarray

    @classmethod
    def of(cls, t: np.ndarray, p: np.ndarray, window: float) -> _Motion:
        v, dt = _window_velocity(t, p, window), np.gradient(t)
        return cls(v, dt, np.linalg.norm(v, axis=1) * dt)

    def along(self, n: np.ndarray) -> np.ndarray:
        """The distance each sample moves along the plane of unit normal ``n`` [m]."""
        return np.linalg.norm(self.v - np.outer(self.v @ n, n), axis=1) * self.dt


def _ransac_normal(
    p: np.ndarray, w: np.ndarray, params: ExtractionParams, axes: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Unit normal of the plane holding the most motion within ``contact_height`` (step 1).

    Three samples drawn (a fixed seed: deterministic), weighted by how far they move
    (``w`` (N,) [m]),
    define a plane; its score is the distance moved by the samples near it, each
    counted ``1 - (d / contact_height)^2`` at distance d (zero beyond: MSAC), times
    ``1 + estimate_up_preference * |n_z|``: a table is likelier than a wall, which
    matters when high lifts and few short strokes put much motion in a stroke's
    vertical side plane. Strokes move along the surface, so the surface plane
    holds all of them; a stroke's vertical side plane holds one. With the tool axes
    ``axes`` (N, 3), each sample counts ``1 - estimate_axis_weight * (1 - |n . axis|)``
    of that. Returns the normal and a point of the plane.
    """
    stride = max(1, len(p) // ESTIMATE_MAX_POINTS)
    q, wq = p[::stride], w[::stride]
    total = float(wq.sum())
    rng = np.random.default_rng(ESTIMATE_SEED)
    prob = wq / total if total > 0 else None
    idx = rng.choice(len(q), (params.estimate_ransac_iterations, 3), replace=True, p=prob)
    a, b, c = q[idx[:, 0]], q[idx[:, 1]], q[idx[:, 2]]
    normals = np.cross(b - a, c - a)
    norms = np.linalg.norm(normals, axis=1)
    ok = norms > 1e-9
    if not ok.any():
        return np.array([0.0, 0.0, 1.0]), p[0]
    normals, a = normals[ok] / norms[ok, None], a[ok]
    d = (q @ normals.T - np.sum(a * normals, axis=1)) / params.contact_height
    held = np.maximum(1.0 - d * d, 0.0)  # MSAC: a tighter fit scores more
    if axes is not None and params.estimate_axis_weight > 0:
        held *= 1.0 - params.estimate_axis_weight * (1.0 - np.abs(axes[::stride] @ normals.T))
    scores = wq @ held
    scores *= 1.0 + params.estimate_up_preference * np.abs(normals[:, 2])
    k = int(np.argmax(scores))  # the first best: deterministic
    return normals[k], a[k]


def _orient(h: np.ndarray, n: np.ndarray, params: ExtractionParams) -> np.ndarray:
    """The sign of n that points where the off-surface samples are (lifts go up from the
    surface, the tool never goes into it); world z (or else +x) breaks a tie.

    Args:
        h: heights of the samples along n from a point of the plane, shape (N,) [m].
    """
    above = float(np.sum(np.maximum(h - params.contact_height, 0.0)))
    below = float(np.sum(np.maximum(-h - params.contact_height, 0.0)))
    if abs(above - below) > 1e-12:
        return n if above > below else -n
    ref = 2 if abs(n[2]) > 1e-6 else 0
    return n if n[ref] >= 0 else -n


def _spread_prior(
    q: np.ndarray, w: np.ndarray, n: np.ndarray, axes: np.ndarray | None = None
) -> np.ndarray:
    """The normal where the contact samples ``q`` (N, 3) [m] leave the plane open.

    Along a line (one straight stroke, scrubbing back and forth; second spread under
    :data:`LINE_SPREAD_RATIO` of the first), the normal is turned to the one closest to
    the tool's mean axis (``axes`` (N, 3) of those samples; world z without them, or when
    the axis is within acos(:data:`AXIS_LINE_MAX`) of the line), among those
    perpendicular to the line. In a blob (one small spot: spread off the plane over
    :data:`BLOB_SPREAD_RATIO` of the second spread in it) it is that axis itself.
    Otherwise ``n`` stays. Spreads and the mean axis are weighted by the distance each
    sample moves (``w`` [m]), so descents and rests do not widen the line; the result
    is on n's side."""
    if w.sum() <= 0:
        return n
    centred = (q - (w @ q) / w.sum()) * np.sqrt(w / w.sum())[:, None]
    sv, vt = np.linalg.svd(centred, full_matrices=False)[1:]
    if sv[0] <= 0:
        return n
    axis = None if axes is None else principal_axis(axes, w)
    up = np.array([0.0, 0.0, 1.0])
    if sv[1] <= LINE_SPREAD_RATIO * sv[0]:
        line = vt[0]
        if axis is not None and abs(float(axis @ line)) <= AXIS_LINE_MAX:
            up = axis
        up = up if up @ n >= 0 else -up
        cand = up - line * float(up @ line)
        norm = float(np.linalg.norm(cand))
        return cand / norm if norm > 1e-6 else n
    if sv[2] > BLOB_SPREAD_RATIO * sv[1]:
        up = up if axis is None else axis
        return up if up @ n >= 0 else -up
    return n


def _refit(
    p: np.ndarray, motion: _Motion, mask: np.ndarray, n: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Plane through the samples ``mask``, each weighted by the distance it moves along
    the current plane (normal ``n``): (unit normal on n's side, weighted centroid)."""
    w = motion.along(n)[mask]
    w = w / w.sum() if np.count_nonzero(w > 0) >= 3 else np.full(w.size, 1.0 / w.size)
    centroid = w @ p[mask]
    normal = np.linalg.svd((p[mask] - centroid) * np.sqrt(w)[:, None], full_matrices=False)[2][-1]
    return (normal if normal @ n >= 0 else -normal), centroid


def _min_area_rectangle(uv: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """Minimum-area enclosing rectangle of 2D points: (angle [rad], lower, upper corner)."""
    try:
        hull = uv[ConvexHull(uv).vertices]
    except QhullError:  # collinear or too few points: an axis-aligned box
        return 0.0, uv.min(axis=0), uv.max(axis=0)
    edges = np.diff(np.vstack([hull, hull[:1]]), axis=0)
    angles = np.unique(np.round(np.mod(np.arctan2(edges[:, 1], edges[:, 0]), math.pi / 2), 12))
    best = None
    for ang in angles:
        c, s = math.cos(ang), math.sin(ang)
        q = hull @ np.array([[c, -s], [s, c]])
        lo, hi = q.min(axis=0), q.max(axis=0)
        area = float(np.prod(hi - lo))
        if best is None or area < best[0] - 1e-15:
            best = (area, float(ang), lo, hi)
    _, ang, lo, hi = best  # type: ignore[misc]  # a hull has at least three edges
    if ang > math.pi / 4:  # fold to (-45, 45] deg: the edge closest to the reference x
        ang -= math.pi / 2
        lo, hi = np.array([-hi[1], lo[0]]), np.array([-lo[1], hi[0]])
    return ang, lo, hi


def estimate_surface(
    t: np.ndarray,
    position: np.ndarray,
    params: ExtractionParams,
    orientation: np.ndarray | None = None,
) -> SurfaceEstimate:
    """Estimate the training surface from a demonstration.

    Args:
        t: sample times, shape (N,), strictly increasing [s].
        position: world positions of the contact point, shape (N, 3) [m].
        params: contact_height, slope_window, slope_threshold, estimate_* fields.
        orientation: contact-frame quaternions (x, y, z, w), shape (N, 4), or None:
            positions alone (so too for a placeholder column or ``estimate_axis_weight``
            0, :func:`extraction.tool_axis.measured_axes`); otherwise the tool's axes
            may choose the plane (step 3 of the module docstring).

    Raises:
        DemonstrationRejected: ``no_contact`` when no plane of contact samples
            can be found (too few samples at the low level, or a degenerate one).
    """
    p = np.asarray(position, dtype=float)
    t = np.asarray(t, dtype=float)
    motion = _Motion.of(t, p, params.slope_window)
    axes = measured_axes(orientation, params)
    plane, failure = _try_plane(t, p, motion, params, None)
    agreement = None
    if axes is not None:
        cand, _ = _try_plane(t, p, motion, params, axes)
        if cand is not None:
            agreement = axis_agreement(cand.normal, axes[cand.mask], motion.w[cand.mask])
            if agreement >= AXIS_AGREEMENT and (
                plane is None
                or (
                    cand.held >= AXIS_MIN_HELD * plane.held
                    and abs(cand.normal[2]) >= abs(plane.normal[2]) + AXIS_LEVEL_GAIN
                )
            ):
                plane = dataclasses.replace(cand, axes_used=True)
    if plane is None:
        raise failure  # type: ignore[misc]  # set whenever plane is None
    n, centroid, mask = plane.normal, plane.centroid, plane.mask
    rms = float(np.sqrt(np.mean(((p[mask] - centroid) @ n) ** 2)))
    wall = abs(n[2]) < WALL_NORMAL_Z
    if wall:  # a wall's x axis is horizontal (the Surface's yaw heading projects onto it)
        u0 = np.cross([0.0, 0.0, 1.0], n)
    else:  # plane basis: projection of world x (or y when x is near the normal), and n x u0
        ref = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        u0 = ref - n * (ref @ n)
    u0 /= np.linalg.norm(u0)
    v0 = np.cross(n, u0)
    uv = (p[mask] - centroid) @ np.column_stack([u0, v0])
    if wall:
        ang, lo, hi = 0.0, uv.min(axis=0), uv.max(axis=0)
    else:
        ang, lo, hi = _min_area_rectangle(uv)
    e1 = math.cos(ang) * u0 + math.sin(ang) * v0
    e2 = np.cross(n, e1)
    size = hi - lo
    if np.any(size <= 0):
        raise DemonstrationRejected(
            "no_contact",
            f"the contact samples span no area on the estimated plane (extents {size.tolist()} m)",
            advice="give the training surface (YAML) or cover the surface with several strokes",
        )
    origin = centroid + lo[0] * e1 + lo[1] * e2
    # yaw whose heading (cos, sin, 0) projects onto e1: heading = e1 + lambda n with zero z
    heading = e1 if wall else e1 - n * (e1[2] / n[2])
    yaw = math.atan2(heading[1], heading[0])
    surface = Surface(
        size=(float(size[0]), float(size[1])), origin=tuple(origin), yaw=yaw, normal=tuple(n)
    )
    return SurfaceEstimate(
        surface=surface,
        normal=n,
        fit_rms=rms,
        contact_samples=int(np.count_nonzero(mask)),
        held_fraction=plane.held,
        axes_used=plane.axes_used,
        axis_agreement=agreement,
        contact_band=params.contact_height,
    )


@dataclass(frozen=True)
class _Plane:
    """A fitted contact plane: unit normal (3,), a point of it (3,) [m], its contact
    samples (N,) bool, the part of the motion within ``contact_height`` of it [-], and
    whether the tool's axes chose it."""

    normal: np.ndarray
    centroid: np.ndarray
    mask: np.ndarray
    held: float
    axes_used: bool = False


def _contact_mask(t: np.ndarray, h: np.ndarray, params: ExtractionParams) -> np.ndarray:
    """Samples within ``contact_height`` of the plane whose height changes slowly."""
    steady = np.abs(window_slope(t, h, params.slope_window)) <= params.slope_threshold
    return (np.abs(h) <= params.contact_height) & steady


def _try_plane(
    t: np.ndarray,
    p: np.ndarray,
    motion: _Motion,
    params: ExtractionParams,
    axes: np.ndarray | None,
) -> tuple[_Plane | None, DemonstrationRejected | None]:
    """Steps 1-2 of the module docstring on samples ``p`` (N, 3) [m] at times ``t`` (N,)
    [s], with or without the tool ``axes`` (N, 3): (the plane, None), or (None, the
    rejection) when no plane of contact samples is found."""
    w = motion.w
    n, point = _ransac_normal(p, w, params, axes)
    n = _orient((p - point) @ n, n, params)
    centroid = point
    mask = _contact_mask(t, (p - point) @ n, params)
    refitted = False
    if np.count_nonzero(mask) >= 3:
        n = _spread_prior(p[mask], w[mask], n, None if axes is None else axes[mask])
    for _ in range(params.estimate_refits):
        if np.count_nonzero(mask) < 3:
            break
        n, centroid = _refit(p, motion, mask, n)
        n = _spread_prior(p[mask], w[mask], n, None if axes is None else axes[mask])
        mask = _contact_mask(t, (p - centroid) @ n, params)
        refitted = True
    if np.count_nonzero(mask) < 3:
        return None, DemonstrationRejected(
            "no_contact",
            "cannot find the training surface: no plane of contact samples "
            f"(normal {np.round(n, 3).tolist()}, {int(np.count_nonzero(mask))} samples)",
            advice="give the training surface (YAML) or press the tool onto a flat surface",
        )
    if not refitted:
        centroid = p[mask].mean(axis=0)
    h = (p - centroid) @ n
    n = _orient(h, n, params)  # a prior may have turned it into the surface
    total = float(w.sum())
    held = float(w[np.abs(h) <= params.contact_height].sum()) / total if total > 0 else 0.0
    return _Plane(n, centroid, mask, held), None
