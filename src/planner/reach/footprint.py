"""The robot base's footprint on the floor and the table's, and their overlap.

The base footprint is the robot's ``footprint`` rectangle [length along base x, width
along base y] (its robot YAML) centred on the base frame and turned by the base yaw; the table footprint is the surface rectangle projected on the
floor (z dropped). Both are convex polygons, so they overlap exactly when no separating
axis exists among their edge normals.
"""

from __future__ import annotations

import math

import numpy as np

from extraction import Surface

from ..errors import InvalidConfig


def base_corners(base_pose: np.ndarray, footprint: np.ndarray, grow: float = 0.0) -> np.ndarray:
    """Corners of the base footprint grown by ``grow`` [m], shape (4, 2) [m], CCW.

    Args:
        base_pose: [x, y, yaw] (m, m, rad).
        footprint: [length, width] of the base, shape (2,) [m].
    """
    x, y, yaw = (float(v) for v in base_pose)
    hx, hy = 0.5 * float(footprint[0]) + grow, 0.5 * float(footprint[1]) + grow
    local = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
    c, s = math.cos(yaw), math.sin(yaw)
    return local @ np.array([[c, s], [-s, c]]) + np.array([x, y])


def table_corners(surface: Surface) -> np.ndarray:
    """Corners of the surface rectangle projected on the floor, shape (4, 2) [m]."""
    L, W = surface.size
    local = np.array([[0.0, 0.0, 0.0], [L, 0.0, 0.0], [L, W, 0.0], [0.0, W, 0.0]])
    return surface.to_world(local)[:, :2]


def _axes(poly: np.ndarray) -> np.ndarray:
    edges = np.roll(poly, -1, axis=0) - poly
    normals = np.column_stack([-edges[:, 1], edges[:, 0]])
    norm = np.linalg.norm(normals, axis=1, keepdims=True)
    return normals[norm[:, 0] > 1e-12] / norm[norm[:, 0] > 1e-12]


def separation(a: np.ndarray, b: np.ndarray) -> float:
    """Largest gap between convex polygons a and b along their edge normals [m]
    (> 0: apart by at least that much; <= 0: they overlap)."""
    best = -math.inf
    for axis in np.vstack([_axes(a), _axes(b)]):
        pa, pb = a @ axis, b @ axis
        best = max(best, float(pb.min() - pa.max()), float(pa.min() - pb.max()))
    return best


def base_clear_of_table(
    base_pose: np.ndarray, footprint: np.ndarray, surface: Surface, clearance: float = 0.0
) -> bool:
    """True when the base footprint ([length, width] [m]) is at least ``clearance`` [m]
    outside the table's."""
    return separation(base_corners(base_pose, footprint), table_corners(surface)) >= clearance


def require_base_clear_of_table(
    base_pose: np.ndarray, footprint: np.ndarray, surface: Surface, field: str = "base"
) -> None:
    """Refuse a base pose whose footprint ([length, width] [m]) overlaps the table's: the
    one check and message of ``cleanplan reach`` and ``cleanplan plan``.

    Raises:
        InvalidConfig: naming ``field`` (exit 2).
    """
    if not base_clear_of_table(base_pose, footprint, surface):
        pose = [round(float(v), 9) for v in base_pose]
        size = [round(float(v), 9) for v in footprint]
        raise InvalidConfig(
            f"base pose {pose}: the {size} m base footprint overlaps the table under the "
            "surface (move the base or the surface)",
            field=field,
        )
