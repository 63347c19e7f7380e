"""Geometry of the replayed tool against the surface: on it, flat, inside, and above it in between.

Surface frame S (docs/formats.md, "Frames"): origin at the ``origin`` corner, z the outward normal
(``surface.normal``, (0, 0, 1) when absent), x the projection of (cos yaw, sin yaw, 0) onto
the plane (along L), y = z x x (along W). A contact point p_W maps to
``p_S = R^T (p_W - origin)`` with R = [x y z]; it is on the surface when
0 <= x_S <= L, 0 <= y_S <= W and z_S = 0.
"""

from __future__ import annotations

import math

import numpy as np

from .item import CheckItem, judge
from .plan_file import PlanData
from .tolerances import CheckTolerances


def surface_rotation(plan: PlanData) -> np.ndarray:
    """World-from-surface rotation, shape (3, 3); columns are the surface x, y, z axes."""
    normal = plan.surface_normal / np.linalg.norm(plan.surface_normal)
    heading = np.array([math.cos(plan.surface_yaw), math.sin(plan.surface_yaw), 0.0])
    x = heading - normal * float(heading @ normal)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(normal, x), normal])


def to_surface(plan: PlanData, points: np.ndarray) -> np.ndarray:
    """World points, shape (N, 3) [m] -> surface-frame points, shape (N, 3) [m]."""
    return (points - plan.surface_origin) @ surface_rotation(plan)


def outside_distance(plan: PlanData, points_surface: np.ndarray, grow: float = 0.0) -> np.ndarray:
    """Signed distance outside the rectangle grown by ``grow`` [m], shape (N,); negative inside."""
    length, width = plan.surface_size
    x, y = points_surface[:, 0], points_surface[:, 1]
    return np.max(np.stack([-grow - x, x - length - grow, -grow - y, y - width - grow]), axis=0)


def _worst(values: np.ndarray, mask: np.ndarray) -> tuple[float, int]:
    """Largest value over ``mask`` (NaN rows ignored): (value, sample) or (nan, -1)."""
    picked = np.where(mask, values, np.nan)
    if not np.any(np.isfinite(picked)):
        return float("nan"), -1
    i = int(np.nanargmax(picked))
    return float(picked[i]), i


def check_contact(
    plan: PlanData, origin: np.ndarray, rotation: np.ndarray, tol: CheckTolerances
) -> list[CheckItem]:
    """Contact samples on the plane, flat and inside; other samples not below the plane.

    Args:
        plan: the plan.
        origin: contact points in the world, shape (N, 3) [m] (NaN rows are skipped).
        rotation: world-from-contact rotations, shape (N, 3, 3).
        tol: tolerances.
    """
    p_s = to_surface(plan, origin)
    replayed = np.all(np.isfinite(p_s), axis=1)
    contact = plan.contact & replayed
    free = ~plan.contact & replayed
    normal = surface_rotation(plan)[:, 2]
    cos_tilt = np.clip(np.einsum("ij,j->i", rotation[:, :, 2], normal), -1.0, 1.0)
    tilt = np.arccos(cos_tilt)
    outside = outside_distance(plan, p_s)
    footprint = outside_distance(plan, p_s, plan.tool_width / 2 + tol.above_footprint_margin) <= 0
    skipped = int(np.count_nonzero(~replayed))
    note = f"; {skipped} non-finite samples not replayed" if skipped else ""

    def at(i: int) -> str:
        return (
            f"sample {i} (t={plan.time[i]:.4f} s) at surface ({p_s[i, 0]:.4f}, {p_s[i, 1]:.4f}) m"
        )

    items = []
    if not np.any(contact):
        for name, unit, limit in (
            ("contact_distance", "m", tol.contact_distance),
            ("contact_tilt", "rad", tol.tilt),
            ("contact_inside", "m", tol.inside_tolerance),
        ):
            items.append(
                judge(
                    name,
                    np.nan,
                    limit,
                    unit=unit,
                    detail="no contact samples: the plan never touches the surface" + note,
                )
            )
    else:
        for name, values, unit, limit, fmt in (
            (
                "contact_distance",
                np.abs(p_s[:, 2]),
                "m",
                tol.contact_distance,
                lambda i: f"{at(i)}, {p_s[i, 2] * 1e3:+.3f} mm from the plane",
            ),
            (
                "contact_tilt",
                tilt,
                "rad",
                tol.tilt,
                lambda i: f"{at(i)}, {math.degrees(tilt[i]):.3f} deg",
            ),
            (
                "contact_inside",
                outside,
                "m",
                tol.inside_tolerance,
                lambda i: (
                    f"{at(i)}, {'outside' if outside[i] > 0 else 'inside'} by "
                    f"{abs(outside[i]) * 1e3:.2f} mm"
                ),
            ),
        ):
            value, i = _worst(values, contact)
            items.append(judge(name, value, limit, unit=unit, detail=fmt(i) + note, sample=i))
    watched = free & footprint
    if not np.any(watched):
        items.append(
            judge(
                "transfer_above",
                0.0,
                tol.above_tolerance,
                unit="m",
                detail="no non-contact sample over the surface" + note,
            )
        )
    else:
        value, i = _worst(-p_s[:, 2], watched)
        items.append(
            judge(
                "transfer_above",
                value,
                tol.above_tolerance,
                unit="m",
                sample=i,
                detail=f"{at(i)}, {abs(p_s[i, 2]) * 1e3:.3f} mm "
                f"{'above' if p_s[i, 2] >= 0 else 'below'} the plane" + note,
            )
        )
    return items
