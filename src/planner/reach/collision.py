"""Collision of the right arm with the table and with the robot's body (Pinocchio + coal).

The URDF's collision meshes are loaded once on the full model
(``pin.buildGeomFromUrdf``) and re-attached to the *reduced*, world-placed arm model of
:class:`~planner.robot.RobotModel`: every link keeps its frame by name in the reduced
model (locked links hang from the universe, already moved to the base pose and the held
torso height), so one forward kinematics of the 7 arm joints places every mesh.

Pairs checked (the URDF has no SRDF; these are our choice, see ``docs/reach.md``):

* every right-arm link from ``r_shoulder_pan_link`` to the finger tips vs the table box;
* the right-arm links from ``r_upper_arm_link`` outward (:data:`ARM_BODY_LINKS`) vs the
  body (:data:`BODY_LINKS`: base, torso, head, stereo head, tilting laser). The shoulder
  pan/lift and upper-arm roll links sit on the torso and always touch it, so they are not
  paired with the body. The left arm is assumed tucked and is not checked.

The table is a box under the surface rectangle (``table_thickness`` thick, grown by
``table_margin`` in the plane) whose top is raised by ``clearance`` above the surface
plane: the tool (not in the URDF) is the only thing allowed to touch the surface, and every
arm link, the gripper included, must stay ``clearance`` above it.
"""

from __future__ import annotations

import functools
import math
import re
from dataclasses import dataclass
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin

from extraction import Surface

from ..errors import InvalidConfig
from ..robot import RobotModel, find_urdf

#: Name of the table's geometry object.
TABLE_NAME = "table"
#: Right-arm links checked against the table (all of them, outward from the shoulder).
ARM_TABLE_PREFIX = "r_"
#: Right-arm links checked against the body.
ARM_BODY_LINKS = (
    "r_upper_arm_link",
    "r_elbow_flex_link",
    "r_forearm_roll_link",
    "r_forearm_link",
    "r_wrist_flex_link",
    "r_gripper_palm_link",
    "r_gripper_l_finger_link",
    "r_gripper_l_finger_tip_link",
    "r_gripper_r_finger_link",
    "r_gripper_r_finger_tip_link",
)
#: Body links the arm must not touch.
BODY_LINKS = (
    "base_link",
    "torso_lift_link",
    "head_pan_link",
    "head_tilt_link",
    "double_stereo_link",
    "laser_tilt_mount_link",
)


@dataclass(frozen=True)
class CollisionParams:
    """The table model.

    Attributes:
        table_thickness: thickness of the table box under the surface [m]. 3 cm: a table
            top; only its top face matters for an arm that stays above it.
        clearance: every arm link stays this far above the surface plane [m]. 1 cm: the
            gripper must never brush the surface the tool is cleaning.
        table_margin: the box extends this far beyond the surface rectangle in its plane
            [m]. 0: the table is the surface (the only one we know of).
        check_body: also check the arm against the robot's body (self-collision).
    """

    table_thickness: float = 0.03
    clearance: float = 0.01
    table_margin: float = 0.0
    check_body: bool = True

    def __post_init__(self) -> None:
        for name in ("table_thickness", "clearance", "table_margin"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v >= 0.0):
                raise InvalidConfig(f"must be a non-negative length [m], got {v!r}", field=name)
        if self.table_thickness <= 0.0:
            raise InvalidConfig("must be positive [m]", field="table_thickness")


def table_placement(surface: Surface, params: CollisionParams) -> tuple[np.ndarray, pin.SE3]:
    """(half extents, shape (3,) [m]; world-from-box centre) of the table box."""
    L, W = surface.size
    m = params.table_margin
    height = params.table_thickness + params.clearance
    half = np.array([0.5 * L + m, 0.5 * W + m, 0.5 * height])
    centre_s = np.array([[0.5 * L, 0.5 * W, params.clearance - 0.5 * height]])
    centre = surface.to_world(centre_s)[0]
    return half, pin.SE3(np.array(surface.rotation), centre)


def package_dir(urdf: Path) -> Path:
    """The folder ``package://<name>/...`` mesh URIs of ``urdf`` resolve against.

    Raises:
        InvalidConfig: no mesh URI, or no ancestor of the URDF holds the package folder.
    """
    match = re.search(r"package://([^/\"']+)/", urdf.read_text())
    if match is None:
        raise InvalidConfig("the URDF names no package:// meshes", source=str(urdf))
    for folder in urdf.parents:
        if (folder / match.group(1)).is_dir():
            return folder
    raise InvalidConfig(
        f"no ancestor of the URDF holds the package '{match.group(1)}'", source=str(urdf)
    )


@functools.lru_cache(maxsize=4)
def _full_geometry(urdf_spec: str) -> tuple[pin.Model, pin.GeometryModel]:
    """(full model, its collision geometry), loaded once per URDF."""
    urdf = find_urdf(urdf_spec)
    full = pin.buildModelFromUrdf(str(urdf))
    geom = pin.buildGeomFromUrdf(
        full, str(urdf), pin.GeometryType.COLLISION, package_dirs=[str(package_dir(urdf))]
    )
    return full, geom


class CollisionChecker:
    """Arm-vs-table and arm-vs-body collision on the robot's reduced model.

    Args:
        robot: the robot model (its reduced model places the meshes).
        surface: the surface the table box lies under (``None``: no table).
        params: the table model.
    """

    def __init__(
        self,
        robot: RobotModel,
        surface: Surface | None,
        params: CollisionParams = CollisionParams(),
    ) -> None:
        self.robot = robot
        self.params = params
        full, full_geom = _full_geometry(robot.urdf)
        model = robot.model
        geom = pin.GeometryModel()
        ids: dict[str, int] = {}
        for g in full_geom.geometryObjects:
            link = full.frames[g.parentFrame].name
            if not model.existFrame(link):
                continue
            fid = model.getFrameId(link)
            frame = model.frames[fid]
            local = full.frames[g.parentFrame].placement.inverse() * g.placement
            obj = pin.GeometryObject(
                g.name, frame.parentJoint, fid, frame.placement * local, g.geometry
            )
            ids[link] = geom.addGeometryObject(obj)
        self.table_id: int | None = None
        if surface is not None:
            half, placement = table_placement(surface, params)
            box = coal.Box(*(2.0 * half))
            self.table_id = geom.addGeometryObject(
                pin.GeometryObject(TABLE_NAME, 0, 0, placement, box)
            )
            for link, gid in ids.items():
                if link.startswith(ARM_TABLE_PREFIX):
                    geom.addCollisionPair(pin.CollisionPair(gid, self.table_id))
        if params.check_body:
            for a in ARM_BODY_LINKS:
                for b in BODY_LINKS:
                    if a in ids and b in ids:
                        geom.addCollisionPair(pin.CollisionPair(ids[a], ids[b]))
        self.geom = geom
        self.data = model.createData()
        self.geom_data = geom.createData()

    def move_table(self, surface: Surface) -> None:
        """Place the table under ``surface`` (same size as the one it was built for)."""
        if self.table_id is None:
            raise InvalidConfig("this checker was built without a table", field="surface")
        _, placement = table_placement(surface, self.params)
        self.geom.geometryObjects[self.table_id].placement = placement

    @property
    def pairs(self) -> list[tuple[str, str]]:
        """The checked pairs, by geometry name."""
        objs = self.geom.geometryObjects
        return [(objs[p.first].name, objs[p.second].name) for p in self.geom.collisionPairs]

    def collides(self, q: np.ndarray) -> bool:
        """True when any checked pair collides at q (Pinocchio configuration, shape (nq,))."""
        return bool(
            pin.computeCollisions(self.robot.model, self.data, self.geom, self.geom_data, q, True)
        )

    def colliding_pairs(self, q: np.ndarray) -> list[tuple[str, str]]:
        """Every colliding pair at q, by geometry name (diagnostics)."""
        pin.computeCollisions(self.robot.model, self.data, self.geom, self.geom_data, q, False)
        objs = self.geom.geometryObjects
        out = []
        for k, pair in enumerate(self.geom.collisionPairs):
            if self.geom_data.collisionResults[k].isCollision():
                out.append((objs[pair.first].name, objs[pair.second].name))
        return out
