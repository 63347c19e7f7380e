"""Curved training parts: contact as the height above a smooth fitted surface.

On a curved or warped part the contact height above the training plane varies by
centimetres along a stroke, so a fixed band around z = 0 misses the contact. The part's
shape is fitted as a quadric height map over the plane, from the lower envelope of the
demonstration (the tool rests on the part; everything else is above it):

1. envelope: in every ``shape_cell`` x ``shape_cell`` cell of the plane (surface-frame
   x, y) visited by at least ``shape_min_cell_samples`` contact-like samples, the
   ``shape_cell_quantile`` of their heights. The tool comes down onto the part, moves
   on it and goes up: samples that move steeply along the normal (``|dz/dt|`` over
   ``slope_window`` above ``shape_min_normal_speed`` and above ``shape_max_slope``
   times the in-plane speed: steeper than any part) are descents or rises, and a run
   of the others is contact-like when it follows a descent (or starts the recording)
   and precedes a rise (or ends it). Rests and transfers in the air lie between a
   rise and a descent;
2. robust fit of ``f(x, y) = c0 + c1 x + c2 y + c3 x^2 + c4 x y + c5 y^2`` by least
   squares, ``shape_iterations`` times keeping the cells whose residual is at most the
   larger of ``shape_fit_tolerance`` and the residuals' median plus
   ``shape_outlier_sigma`` robust sigmas (cells only crossed in the air lie above the
   part and drop out);
3. curved when the plane (the first three terms alone, fitted to the same cells) leaves
   an RMS residual above ``shape_flat_rms``, the quadric at most ``shape_gain`` times
   it, and at least ``shape_min_cells`` cells are fitted;
4. a slow, low lift and its transfer are not steep, and a transfer between two flat
   strokes fits a ridge: a curved fit is made again without the upper part of every
   lift that rose from the plane's contact band and came back to it
   (:func:`lift_bodies`); the part is curved only when that fit says so too.

On a curved part the extraction takes the contact height as ``z - f(x, y)``.

The deviation of the part from the plane is the peak-to-peak of ``f`` minus its
best-fitting plane over the envelope cells.

Notation: surface-frame samples (x, y, z) [m], shape (N, 3).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

from .lifts import find_lifts
from .params import ExtractionParams
from .runs import true_runs

#: Scale of the median absolute deviation of normal residuals to their sigma [-].
MAD_TO_SIGMA = 1.4826


@dataclass(frozen=True)
class HeightMap:
    """The fitted shape of the training part over its plane.

    Attributes:
        coefficients: quadric coefficients (c0..c5), shape (6,) [m, -, -, 1/m, 1/m, 1/m].
        curved: the part is curved: contact heights are taken above ``f``.
        plane_rms: RMS residual of the best plane through the envelope cells [m].
        map_rms: RMS residual of the quadric [m].
        deviation: peak-to-peak of the quadric minus that plane over the cells [m].
        cells: number of envelope cells kept in the fit.
        used: the contact heights were taken above the fitted shape (the part is curved).
        flat_without_lifts: a first fit looked curved, but without the bodies of the
            lifts from the plane the part is flat (:func:`fit_height_map`).
    """

    coefficients: np.ndarray
    curved: bool
    plane_rms: float
    map_rms: float
    deviation: float
    cells: int
    used: bool = False
    flat_without_lifts: bool = False

    def height(self, xy: np.ndarray) -> np.ndarray:
        """f(x, y) at surface-frame points, shape (N, 2) -> (N,) [m]."""
        return _design(np.asarray(xy, dtype=float)) @ self.coefficients

    def to_dict(self) -> dict[str, Any]:
        """JSON-able summary."""
        return {
            "curved": self.curved,
            "plane_rms": round(self.plane_rms, 6),
            "map_rms": round(self.map_rms, 6),
            "deviation_from_plane": round(self.deviation, 6),
            "cells": self.cells,
            "used": self.used,
            "flat_without_lifts": self.flat_without_lifts,
            "coefficients": [round(float(c), 9) for c in self.coefficients],
        }


def _design(xy: np.ndarray) -> np.ndarray:
    x, y = xy[:, 0], xy[:, 1]
    return np.column_stack([np.ones_like(x), x, y, x * x, x * y, y * y])


def _envelope(points: np.ndarray, cell: float, min_samples: int, quantile: float) -> np.ndarray:
    """One point per cell with at least ``min_samples`` samples: the mean (x, y) of the
    cell's samples and the ``quantile`` of their heights (a low one: the tool rests on
    the part, and the minimum of many noisy samples sits lower the more there are)."""
    if len(points) == 0:
        return points
    ij = np.floor(points[:, :2] / cell).astype(np.int64)
    ij -= ij.min(axis=0)
    key = ij[:, 0] * (int(ij[:, 1].max()) + 1) + ij[:, 1]  # one integer per cell
    keys, inverse, counts = np.unique(key, return_inverse=True, return_counts=True)
    order = np.lexsort((points[:, 2], inverse))  # by cell, then by height
    first = np.searchsorted(inverse[order], np.arange(len(keys)))
    rank = first + np.floor(quantile * (counts - 1)).astype(np.int64)
    low = points[order[rank]]
    low[:, 0] = np.bincount(inverse, points[:, 0]) / counts
    low[:, 1] = np.bincount(inverse, points[:, 1]) / counts
    return low[counts >= min_samples]


def contact_like(t: np.ndarray, points: np.ndarray, params: ExtractionParams) -> np.ndarray:
    """Samples between a descent and a rise (see the module docstring), shape (N,) bool."""
    h = _window_rate(t, points, params.slope_window)
    vz, vxy = np.abs(h[:, 2]), np.linalg.norm(h[:, :2], axis=1)
    steep = (vz > params.shape_min_normal_speed) & (vz > params.shape_max_slope * vxy)
    like = np.zeros(len(t), dtype=bool)
    steps = true_runs(steep)
    # the direction of a descent or a rise is that of its mean rate (a one-sample run's
    # end points are the same sample: their difference has no sign)
    sign = [np.sign(float(np.sum(h[a:b, 2]))) for a, b in steps]
    for a, b in true_runs(~steep):
        before = next(
            (sg for (s0, s1), sg in zip(steps[::-1], sign[::-1], strict=True) if s1 <= a), None
        )
        after = next((sg for (s0, s1), sg in zip(steps, sign, strict=True) if s0 >= b), None)
        if (before is None or before < 0) and (after is None or after > 0):
            like[a:b] = True
    return like


def lift_bodies(z: np.ndarray, params: ExtractionParams) -> np.ndarray:
    """Samples in the upper part of a lift-off from the plane, shape (N,) bool.

    A lift of :func:`extraction.lifts.find_lifts` on the heights above the plane whose
    lowest samples on both sides (up to the neighbouring lifts) are in the plane's
    contact band rose from the plane and came back to it: around its peak, the
    contiguous samples higher than ``shape_lift_body`` of its prominence below the peak
    are in the air, however slowly the tool rose (a slow, low lift and its transfer are
    not steep). A bump of a curved part's height has a side off the plane: kept.
    """
    z = np.asarray(z, dtype=float)
    lifts = find_lifts(z, np.abs(z) <= params.contact_height, params)
    body = np.zeros(len(z), dtype=bool)
    bounds = [0, *lifts.peaks.tolist(), len(z)]
    for k, prom in enumerate(lifts.prominences.tolist()):
        lo, p, hi = bounds[k], bounds[k + 1], bounds[k + 2]
        if max(abs(z[lo:p].min()), abs(z[p + 1 : hi].min())) > params.contact_height:
            continue
        below = np.flatnonzero(z <= z[p] - params.shape_lift_body * prom)
        left, right = below[below < p], below[below > p]
        body[(left[-1] + 1 if left.size else 0) : (right[0] if right.size else len(z))] = True
    return body


def _window_rate(t: np.ndarray, x: np.ndarray, window: float) -> np.ndarray:
    """Rate of change of x (N, d) over a centred time window, shape (N, d) [units/s]."""
    lo = np.maximum(t - 0.5 * window, t[0])
    hi = np.minimum(t + 0.5 * window, t[-1])
    span = np.maximum(hi - lo, np.finfo(float).tiny)
    cols = [
        (np.interp(hi, t, x[:, k]) - np.interp(lo, t, x[:, k])) / span for k in range(x.shape[1])
    ]
    return np.column_stack(cols)


def fit_height_map(t: np.ndarray, points: np.ndarray, params: ExtractionParams) -> HeightMap:
    """Fit the part's shape under the demonstration (see the module docstring).

    The fit is made twice when the first says curved: the second leaves out the
    bodies of the lifts from the plane (:func:`lift_bodies`). The part is curved only
    when both say so (a slow, low transfer in the air between two flat strokes fits a
    ridge); the first fit, on more cells, is then returned.

    Args:
        t: sample times, shape (N,), strictly increasing [s].
        points: samples in the training-surface frame, shape (N, 3) [m].
        params: shape_*, slope_window, slope_threshold, lift_*, contact_height.
    """
    points = np.asarray(points, dtype=float)
    like = contact_like(np.asarray(t, dtype=float), points, params)
    shape = _fit(points[like], params)
    if not shape.curved:
        return shape
    flat = _fit(points[like & ~lift_bodies(points[:, 2], params)], params)
    return shape if flat.curved else dataclasses.replace(flat, flat_without_lifts=True)


def _fit(points: np.ndarray, params: ExtractionParams) -> HeightMap:
    """The robust quadric fit of the envelope of ``points``, shape (M, 3) [m]."""
    env = _envelope(
        points, params.shape_cell, params.shape_min_cell_samples, params.shape_cell_quantile
    )
    zero = HeightMap(np.zeros(6), False, 0.0, 0.0, 0.0, len(env))
    if len(env) < 12:
        return zero
    keep = np.ones(len(env), dtype=bool)
    coef = np.zeros(6)
    for _ in range(params.shape_iterations):
        A = _design(env[keep, :2])
        coef = np.linalg.lstsq(A, env[keep, 2], rcond=None)[0]
        resid = env[:, 2] - _design(env[:, :2]) @ coef
        kept = resid[keep]
        centre = float(np.median(kept))
        spread = MAD_TO_SIGMA * float(np.median(np.abs(kept - centre)))
        limit = max(params.shape_fit_tolerance, centre + params.shape_outlier_sigma * spread)
        new = resid <= limit
        if new.sum() < 12 or np.array_equal(new, keep):
            break
        keep = new
    A = _design(env[keep, :2])
    z = env[keep, 2]
    map_rms = float(np.sqrt(np.mean((z - A @ coef) ** 2)))
    plane = np.linalg.lstsq(A[:, :3], z, rcond=None)[0]
    plane_rms = float(np.sqrt(np.mean((z - A[:, :3] @ plane) ** 2)))
    shape = A @ coef - A[:, :3] @ plane
    curved = (
        plane_rms > params.shape_flat_rms
        and map_rms <= params.shape_gain * plane_rms
        and int(keep.sum()) >= params.shape_min_cells
    )
    return HeightMap(coef, bool(curved), plane_rms, map_rms, float(np.ptp(shape)), int(keep.sum()))
