"""The working direction of a uni-directional tool (``docs/formats.md``, contact frame).

A uni-directional tool (a squeegee, a sweeper, a lint roller) may only move along its
working direction while it touches the surface: the contact frame's x axis. At every
contact sample whose neighbours are in contact too and whose contact point moves at least
``direction_min_speed`` along the surface, the angle between the x axis (projected on the
surface plane) and the direction of motion must stay within ``direction_tolerance``. The
direction of motion is the displacement of the replayed contact point, projected on the
plane, between the samples ``direction_baseline`` behind and ahead along the same contact
run (arc length in the plane); samples closer than that to a run's ends are not judged. The tool's class is
tools.yaml's, not the plan's. Omni-directional tools get an ``info`` row.
"""

from __future__ import annotations

import math

import numpy as np

from .contact import surface_rotation
from .item import CheckItem, judge
from .plan_file import PlanData
from .robot_file import ToolFile
from .tolerances import CheckTolerances


def check_direction(
    plan: PlanData,
    tool: ToolFile,
    origin: np.ndarray,
    rotation: np.ndarray,
    tol: CheckTolerances,
) -> CheckItem:
    """``working_direction``: the largest angle [rad] between a uni-directional tool's x
    axis and its motion along the surface.

    Args:
        origin: replayed contact points, shape (N, 3) [m] (NaN rows skipped).
        rotation: world-from-contact rotations, shape (N, 3, 3).
    """
    if tool.tool_class != "unidirectional":
        return judge(
            "working_direction",
            0.0,
            None,
            unit="rad",
            detail=f"{tool.name} is {tool.tool_class}: any direction",
        )
    n = plan.time.size
    normal = surface_rotation(plan)[:, 2]
    inner = np.zeros(n, dtype=bool)
    if n >= 3:
        inner[1:-1] = plan.contact[:-2] & plan.contact[1:-1] & plan.contact[2:]
    rows = np.flatnonzero(inner)
    if rows.size == 0:
        return judge(
            "working_direction",
            math.nan,
            tol.direction_tolerance,
            unit="rad",
            detail="no contact sample with both neighbours in contact, so no motion "
            "to judge (a plan sampled too sparsely: a higher --rate)",
        )
    with np.errstate(invalid="ignore", divide="ignore"):
        velocity = (origin[rows + 1] - origin[rows - 1]) / (
            plan.time[rows + 1] - plan.time[rows - 1]
        )[:, None]
        velocity -= np.outer(velocity @ normal, normal)
        speed = np.linalg.norm(velocity, axis=1)
        motion = _baseline_motion(plan.contact, origin, normal, rows, tol.direction_baseline)
        axis = rotation[rows, :, 0]
        axis = axis - np.outer(axis @ normal, normal)
        cos = np.einsum("ij,ij->i", axis, motion) / (
            np.linalg.norm(axis, axis=1) * np.linalg.norm(motion, axis=1)
        )
    moving = (speed >= tol.direction_min_speed) & np.all(np.isfinite(motion), axis=1)
    if not np.any(moving):
        return judge(
            "working_direction",
            math.nan,
            tol.direction_tolerance,
            unit="rad",
            detail=f"no contact sample moves at {tol.direction_min_speed} m/s or more",
        )
    angle = np.where(moving, np.arccos(np.clip(np.nan_to_num(cos, nan=-1.0), -1.0, 1.0)), -1.0)
    k = int(np.argmax(angle))
    i = int(rows[k])
    return judge(
        "working_direction",
        angle[k],
        tol.direction_tolerance,
        unit="rad",
        sample=i,
        detail=f"sample {i} (t={plan.time[i]:.4f} s): {tool.name}'s x axis "
        f"{math.degrees(angle[k]):.2f} deg from its motion at {speed[k]:.3f} m/s",
    )


def _baseline_motion(
    contact: np.ndarray, origin: np.ndarray, normal: np.ndarray, rows: np.ndarray, baseline: float
) -> np.ndarray:
    """Displacement [m] of the contact point, projected on the plane, between the samples
    ``baseline`` [m] of in-plane arc length behind and ahead of each of ``rows``, within
    its contact run; NaN rows where the run does not extend that far. Shape (len(rows), 3).
    """
    flat = origin - np.outer(origin @ normal, normal)
    step = np.linalg.norm(np.diff(flat, axis=0), axis=1)
    step = np.where(contact[1:] & contact[:-1] & np.isfinite(step), step, np.nan)
    out = np.full((rows.size, 3), np.nan)
    # contact runs: [start, stop) with the arc length from each run's start
    edges = np.flatnonzero(np.diff(np.r_[False, contact, False].astype(np.int8)))
    for start, stop in zip(edges[0::2], edges[1::2], strict=True):
        if stop - start < 3:
            continue
        arc = np.r_[0.0, np.cumsum(np.nan_to_num(step[start : stop - 1], nan=np.inf))]
        inside = rows[(rows >= start) & (rows < stop)]
        if inside.size == 0 or not np.isfinite(arc[-1]):
            continue
        s = arc[inside - start]
        back = np.searchsorted(arc, s - baseline, side="right") - 1
        ahead = np.searchsorted(arc, s + baseline, side="left")
        ok = (s - baseline >= 0.0) & (s + baseline <= arc[-1]) & (back >= 0) & (ahead < arc.size)
        where = np.flatnonzero(np.isin(rows, inside))[ok]
        out[where] = flat[start + ahead[ok]] - flat[start + back[ok]]
    return out
