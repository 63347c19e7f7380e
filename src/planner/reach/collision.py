"""Collision of the arm with the table and with the robot itself (Pinocchio + coal).

The reach map does not use this mesh model: it holds the planner's collision scene at its
margins (:mod:`.scene`). :func:`table_placement` places the table box of both; the mesh
checker serves the rest-pose search (``docs/reach.md``).

The geometry is the robot's (:func:`planner.robot.robot_geometry`): the URDF's collision
meshes on the reduced, world-placed arm model, so one forward kinematics of the arm
joints places every mesh. Pairs checked:

* every collision object of the robot vs the table box (held objects too: a base or a
  held arm inside the table is as wrong as a moving link);
* the self-collision pairs that the robot's SRDF leaves enabled and of which at least one
  object moves with the arm (``RobotGeometry.self_pairs``).

The table is a box under the surface rectangle (``table_thickness`` thick, grown by
``table_margin`` in the plane) whose top is raised by ``clearance`` above the surface
plane: the tool (not in the URDF) is the only thing allowed to touch the surface, and every
robot link, the gripper included, must stay ``clearance`` above it.

:meth:`CollisionChecker.collides` runs coal's broad phase first (``broad_phase``: the
world-aligned bounding box of every object, all against all, :data:`BROAD_PHASE`), and
coal's exact test only on the checked pairs whose boxes overlap. The boxes enclose the
objects, so a pair whose boxes are apart cannot collide: the verdict is the one of the
exact test on every pair, at a fraction of the cost (measured on the PR2's 226 pairs:
23 us against 150 us per collision-free configuration).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import coal
import numpy as np
import pinocchio as pin

from extraction import Surface

from ..errors import InvalidConfig
from ..robot import RobotModel, robot_geometry

#: Name of the table's geometry object.
TABLE_NAME = "table"
#: Pinocchio's wrapper of the coal broad-phase manager :meth:`CollisionChecker.collides`
#: uses. The all-pairs box test is the fastest for a few dozen objects (the dynamic AABB
#: tree gave the same verdicts, about 2x slower); coal's sweep-and-prune manager missed
#: collisions in 3 of 4000 random PR2 configurations, so it is not used.
BROAD_PHASE = "BroadPhaseManager_NaiveCollisionManager"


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
        check_body: also check the SRDF's self-collision pairs.
        broad_phase: run coal's broad phase before the exact test (the same verdicts;
            False: the exact test on every pair, as a reference).
    """

    table_thickness: float = 0.03
    clearance: float = 0.01
    table_margin: float = 0.0
    check_body: bool = True
    broad_phase: bool = True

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


class CollisionChecker:
    """Robot-vs-table and self-collision on the robot's reduced model.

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
        scene = robot_geometry(robot)
        geom = pin.GeometryModel(scene.geom)
        self.table_id: int | None = None
        if surface is not None:
            half, placement = table_placement(surface, params)
            box = coal.Box(*(2.0 * half))
            self.table_id = geom.addGeometryObject(
                pin.GeometryObject(TABLE_NAME, 0, 0, placement, box)
            )
            for gid in range(scene.geom.ngeoms):
                geom.addCollisionPair(pin.CollisionPair(gid, self.table_id))
        if params.check_body:
            for a, b in scene.self_pairs:
                geom.addCollisionPair(pin.CollisionPair(a, b))
        self.geom = geom
        self.data = robot.model.createData()
        self.geom_data = geom.createData()
        self.manager = (
            getattr(pin, BROAD_PHASE)(robot.model, geom, self.geom_data)
            if params.broad_phase
            else None
        )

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
        if self.manager is not None:
            return bool(pin.computeCollisions(self.robot.model, self.data, self.manager, q, True))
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
