"""Self pairs in collision at the rest pose that the SRDF leaves enabled.

MoveIt's setup assistant writes ``<disable_collisions reason="Default">`` for the link
pairs in collision in the robot's default pose, and ``reason="Adjacent"`` for neighbours;
some published SRDFs have neither (example-robot-data's Kinova and Unitree Z1). A pair
whose meshes touch at rest touches in every plan, since every plan starts and ends
there: ``cleanplan check`` (which measures every pair the SRDF enables) would refuse
each one. So the planner refuses such a robot before any work, naming the pairs and the
SRDF line that disables them.
"""

from __future__ import annotations

import functools

import coal
import numpy as np
import pinocchio as pin

from ..errors import InvalidConfig
from .geometry import robot_geometry
from .model import RobotModel

__all__ = ["default_contacts", "require_no_default_contact"]

#: Pairs a refusal names before "and N more" [-]: all of them, in practice (an empty
#: SRDF of a 7-link arm has about 8; naming 3 made a user rerun once per 3 lines).
NAMED_PAIRS = 100


@functools.lru_cache(maxsize=8)
def default_contacts(robot: RobotModel) -> tuple[tuple[str, str], ...]:
    """The (link, link) pairs, SRDF-enabled and at least one moving with the arm, whose
    collision meshes intersect at ``robot.rest`` (coal's collision test on the meshes
    themselves, not their hulls), in the geometry's pair order; cached per model."""
    geometry = robot_geometry(robot)
    data = geometry.model.createData()
    gdata = pin.GeometryData(geometry.geom)
    pin.updateGeometryPlacements(
        geometry.model, data, geometry.geom, gdata, robot.to_config(np.asarray(robot.rest))
    )
    objects = geometry.geom.geometryObjects
    found: list[tuple[str, str]] = []
    request = coal.CollisionRequest()
    for a, b in geometry.self_pairs:
        if geometry.links[a] == geometry.links[b]:
            continue
        result = coal.CollisionResult()
        pose_a = coal.Transform3s(gdata.oMg[a].rotation, gdata.oMg[a].translation)
        pose_b = coal.Transform3s(gdata.oMg[b].rotation, gdata.oMg[b].translation)
        if coal.collide(objects[a].geometry, pose_a, objects[b].geometry, pose_b, request, result):
            pair = (geometry.links[a], geometry.links[b])
            if pair not in found:
                found.append(pair)
    return tuple(found)


def require_no_default_contact(robot: RobotModel) -> None:
    """Raise :class:`InvalidConfig` naming the robot's SRDF when :func:`default_contacts`
    finds a pair, with the ``<disable_collisions>`` lines that would disable them."""
    pairs = default_contacts(robot)
    if not pairs:
        return
    lines = " ".join(
        f'<disable_collisions link1="{a}" link2="{b}" reason="Default"/>'
        for a, b in pairs[:NAMED_PAIRS]
    )
    more = f" (and {len(pairs) - NAMED_PAIRS} more)" if len(pairs) > NAMED_PAIRS else ""
    raise InvalidConfig(
        f"{len(pairs)} link pair(s) the SRDF enables are in collision at the rest pose, so "
        f"every plan would fail the check's self_clearance: {lines}{more}; where the links "
        "touch by design (neighbours, a gripper's jaws) add these lines to a copy of the "
        "SRDF and point the robot file's srdf at it, else change its rest or fixed_joints",
        source=str(robot.srdf_path),
        field="disable_collisions",
    )
