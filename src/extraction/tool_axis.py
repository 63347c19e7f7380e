"""The tool's axis as evidence for the training surface's normal.

The demonstration's orientation is the contact frame's (docs/formats.md): its z axis is
the outward surface normal while the tool is applied. Where positions leave a plane open
(one spot scrubbed, one line wiped) the axis decides; where a recording's frame does not
follow that convention (a flange frame whose z lies in the surface), the axis must not
overrule the positions. The axes may only turn the plane toward level
(:data:`AXIS_LEVEL_GAIN`), so one kind of broken frame is not caught: a frame that stays
upright while a wall is wiped (fixed to the world, or a tool held with its z up) can turn
the wall into a level plane through a line of its strokes (3 of 50 simulated walls with
such a frame); ``--surface`` or ``estimate_axis_weight=0`` avoid it. This module turns
quaternions into axes, says when a column is a placeholder, and measures how well the
axes agree with a plane.

Notation: quaternions (x, y, z, w), shape (N, 4); axes unit vectors, shape (N, 3);
weights w [m] (the distance each sample moves).
"""

from __future__ import annotations

import numpy as np

from .params import ExtractionParams

__all__ = [
    "AXIS_AGREEMENT",
    "AXIS_LEVEL_GAIN",
    "AXIS_MIN_HELD",
    "CONSTANT_AXES_SPREAD",
    "axis_agreement",
    "measured_axes",
    "principal_axis",
    "tool_axes",
]

#: Tool axes that never vary by more than this (per component) are a placeholder column
#: (identity quaternions written for a position-only recording): not used [-].
CONSTANT_AXES_SPREAD = 1e-6
#: The axes are used only when the motion-weighted median |n . axis| over the plane's
#: contact samples is at least this (cos 30 deg): a tool held within 30 degrees of the
#: plane's normal [-].
AXIS_AGREEMENT = 0.866
#: ... and when the plane they chose holds at least this part of the motion that the plane
#: of positions alone holds (a plane through a mere line of the strokes is no surface) [-].
AXIS_MIN_HELD = 0.3
#: ... and only when that plane is more level: |n_z| larger by at least this than the
#: positions' plane's (the axes may turn a plane toward level, never away from it) [-].
AXIS_LEVEL_GAIN = 0.1


def tool_axes(orientation: np.ndarray) -> np.ndarray:
    """The contact frame's z axis in the world frame per quaternion (x, y, z, w), shape
    (N, 4) -> (N, 3) unit vectors (q and -q give the same axis)."""
    x, y, z, w = np.asarray(orientation, dtype=float).T
    return np.column_stack(
        [2.0 * (x * z + w * y), 2.0 * (y * z - w * x), 1.0 - 2.0 * (x * x + y * y)]
    )


def measured_axes(orientation: np.ndarray | None, params: ExtractionParams) -> np.ndarray | None:
    """The tool axes (N, 3), or None when they carry no evidence: no orientation,
    ``estimate_axis_weight`` 0, or a z axis that never varies by more than
    :data:`CONSTANT_AXES_SPREAD` (a placeholder column)."""
    if orientation is None or params.estimate_axis_weight <= 0:
        return None
    axes = tool_axes(orientation)
    if float(np.ptp(axes, axis=0).max()) < CONSTANT_AXES_SPREAD:
        return None
    return axes


def principal_axis(axes: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Sign-free weighted mean direction of ``axes`` (N, 3): the principal eigenvector of
    sum w a a^T, shape (3,) (its sign is arbitrary)."""
    return np.linalg.eigh((axes * w[:, None]).T @ axes)[1][:, -1]


def axis_agreement(n: np.ndarray, axes: np.ndarray, w: np.ndarray) -> float:
    """Median of |n . axis| over samples weighted by ``w`` [m] (uniform when every weight
    is 0), in [0, 1]: 1 when the tool was held along the normal ``n`` (3,)."""
    c = np.abs(axes @ n)
    if c.size == 0:
        return 0.0
    w = w if float(w.sum()) > 0 else np.ones_like(c)
    order = np.argsort(c, kind="stable")
    cum = np.cumsum(w[order])
    return float(c[order][np.searchsorted(cum, 0.5 * cum[-1])])
