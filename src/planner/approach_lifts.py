"""Approach lifts the arm cannot reach: the stroke is entered from the transfer instead.

The tiling puts a lift waypoint (contact False) above each stroke's first and last
contact point, so that the tool leaves and meets the surface along its normal. On a wall
in front of the PR2 the lift above a stroke that starts at the bottom edge lies toward the
robot, where the elbow is already at its limit: the tracking lowers it to 1 cm
(:mod:`planner.ik.lifts`) and still cannot reach it, while the contact point below it is
reachable. Such a lift is not needed to clean: :func:`without_lift` drops it, the tool
then comes down onto the stroke's first point (or leaves its last one) along the straight
line from (to) the neighbouring transfer waypoint, and the transitions are judged as
ever (raised via points where a leg sags toward the surface, the timing's proofs, the
check's ``transfer_above`` row). Only a lift next to a contact waypoint, in a run of at
least two lifts, is dropped, so two strokes are never joined directly.
"""

from __future__ import annotations

import numpy as np

from .path import SurfacePath

#: Approach or retreat lifts dropped per plan, at most [-]: each drop costs one more
#: tracking of the path, and only paths that would otherwise fail pay it. 4: two strokes
#: starting at a wall's bottom edge, each with its lift before and after.
MAX_DROPPED_LIFTS = 4


def droppable(path: SurfacePath, k: int) -> bool:
    """Whether waypoint k is a lift next to a contact waypoint, in a run of >= 2 lifts."""
    n = len(path)
    if not 0 <= k < n or path.contact[k]:
        return False
    beside = (k + 1 < n and path.contact[k + 1]) or (k > 0 and path.contact[k - 1])
    others = (k + 1 < n and not path.contact[k + 1]) or (k > 0 and not path.contact[k - 1])
    return bool(beside and others)


def without_lift(path: SurfacePath, k: int) -> SurfacePath:
    """``path`` without waypoint k."""
    keep = np.ones(len(path), dtype=bool)
    keep[k] = False
    return SurfacePath(
        position=path.position[keep],
        orientation=path.orientation[keep],
        contact=path.contact[keep],
        stroke=path.stroke[keep],
        surface=path.surface,
        tool_class=path.tool_class,
    )
