"""Finer contact waypoints where the timed path leaves the surface between two of them.

The IK holds each contact waypoint within ``ik.contact_tolerance`` of the surface plane
(0.4 mm); the stroke timing's spline joins consecutive waypoints' joint configurations,
and between two of them the contact point follows whatever curve that spline makes in
space. Where the joint path bends sharply (a joint that moved at the per-step bound
stops, as the tracking leaves a collision margin or a joint limit), the spline
overshoots the bend and the contact point sinks into (or lifts off) the surface by more
than the waypoints' own error: 0.58 mm was measured between two waypoints at 0.28 and
0.34 mm on a Panda squeegee stroke. :func:`densify_contact` halves the waypoint spacing
around such a sample; the planner then tracks and times the path again
(:func:`planner.pipeline.plan_path`, ``CONTACT_ROUNDS``), so the spline is pinned to the
surface at the new waypoints too.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from .path import SurfacePath

#: Contact waypoints on each side of the one nearest the failing sample whose intervals
#: get a midpoint [-]: 3 covers the spline's reach (a cubic's overshoot at a bend spreads
#: over the neighbouring intervals) and adds at most 6 waypoints per round.
REFINE_SPAN = 3


def densify_contact(path: SurfacePath, point: np.ndarray, span: int = REFINE_SPAN) -> SurfacePath:
    """``path`` with a midpoint inserted in every interval between two consecutive
    contact waypoints of one stroke within ``span`` waypoints of the contact waypoint
    nearest ``point`` (3,) [m] (world frame), that waypoint's stroke. Midpoints interpolate position
    linearly and orientation by slerp; they are contact waypoints of that stroke.
    Returns ``path`` itself when there is no such interval."""
    contact = np.flatnonzero(path.contact)
    if contact.size == 0:
        return path
    near = int(contact[np.argmin(np.linalg.norm(path.position[contact] - point, axis=1))])
    lo, hi = max(near - span, 0), min(near + span, len(path) - 1)
    own = (path.stroke == path.stroke[near]) & path.contact
    at = [j for j in range(lo, hi) if own[j] and own[j + 1]]
    if not at:
        return path
    idx = np.array(at, dtype=int)
    position = 0.5 * (path.position[idx] + path.position[idx + 1])
    orientation = np.array(
        [
            Slerp([0.0, 1.0], Rotation.from_quat(path.orientation[[j, j + 1]]))(0.5).as_quat(
                canonical=True
            )
            for j in at
        ]
    )
    return SurfacePath(
        position=np.insert(path.position, idx + 1, position, axis=0),
        orientation=np.insert(path.orientation, idx + 1, orientation, axis=0),
        contact=np.insert(path.contact, idx + 1, True),
        stroke=np.insert(path.stroke, idx + 1, path.stroke[idx]),
        surface=path.surface,
        tool_class=path.tool_class,
    )
