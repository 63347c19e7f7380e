"""The reach map's collision test: the planner's collision scene, asked yes or no.

A point the map calls reachable must be one the planner's IK reaches, so the map judges a
solution with the collision model the planner's tracking holds
(:class:`planner.ik.collision_scene.CollisionScene`, built exactly as the tracking builds
it from :class:`~planner.ik.IKParams`): the convex hull of every URDF collision object, the
table box whose top face is the surface plane, the scene's pairs (every moving object vs
the table, the SRDF's self pairs, every moving object vs every held one; the pairs in
contact at rest and the one-joint pairs left out, as the scene leaves them out) and each
pair's required distance (``collision_margin`` from the table, ``self_collision_margin``
between two links). A configuration collides when some pair is closer than its required
distance: when the scene's ``clearance(q)`` is negative, the test by which the planner's
seed puts a branch first (:mod:`planner.ik.branches`) and which its tracking must meet
within ``collision_tolerance``.

Speed: the scene's own query measures distances, witness points and their Jacobians
(about 430 us per PR2 configuration); the map needs only the verdict. So the scene's hulls,
table and pairs go into a Pinocchio geometry model, each pair's coal collision request
gets its required distance as ``security_margin`` (coal calls a pair in collision when its
distance is below it), and Pinocchio's all-pairs bounding-box broad phase
(:data:`~planner.reach.collision.BROAD_PHASE`, which inflates each object's box by half the
largest margin of its pairs, so no pair within its margin is skipped) runs first: about
12 us per configuration. Verdicts: those of ``clearance(q) < 0`` on 3000 random and 1200
boundary configurations (bisected to the margin) of each bundled robot, and on 300 and 80
in ``tests/test_reach_scene.py``; at the margin itself, within GJK's tolerance, coal's
test may call a pair in collision that coal's distance puts a hair outside (18 of the
3600 boundary configurations), never the other way.
"""

from __future__ import annotations

import functools

import numpy as np
import pinocchio as pin

from extraction import Surface

from ..errors import InvalidConfig
from ..ik.params import IKParams
from ..robot import RobotModel, robot_geometry
from .collision import BROAD_PHASE, TABLE_NAME, CollisionParams, table_placement


def planning_scene(robot: RobotModel, surface: Surface, ik: IKParams):
    """The :class:`~planner.ik.collision_scene.CollisionScene` the planner's tracking
    builds for ``surface`` with the margins of ``ik`` (``planner.ik.tracking``)."""
    # Imported here: planner.ik.collision_scene imports planner.reach.collision, so a
    # module-level import would close an import cycle through planner.reach.
    from ..ik.collision_scene import CollisionScene

    return CollisionScene(
        robot,
        surface,
        ik.collision_margin,
        ik.collision_tolerance,
        self_margin=ik.self_collision_margin,
    )


def scene_table(surface: Surface) -> pin.SE3:
    """Where the planner's scene puts the table box under ``surface`` (world from box
    centre): the default thickness, its top face the surface plane."""
    return table_placement(surface, CollisionParams(clearance=0.0))[1]


@functools.lru_cache(maxsize=16)
def _template(
    robot: RobotModel, surface: Surface, margin: float, self_margin: float, tolerance: float
) -> tuple[pin.GeometryModel, int, np.ndarray, tuple[tuple[str, str], ...]]:
    """(geometry model: the scene's hulls, its table and its planning pairs; the table's
    object index; each pair's required distance [m]; each pair's link names), made once
    per robot object, table size and margins: the pairs and their required distances do
    not depend on where the table lies (the table's pairs are every moving object's, and
    only self pairs are dropped at rest), so every checker of that size copies the model
    and places its own table."""
    from ..ik.collision_scene import TABLE

    ik = IKParams(
        collision_margin=margin, self_collision_margin=self_margin, collision_tolerance=tolerance
    )
    scene = planning_scene(robot, surface, ik)
    objects = robot_geometry(robot).geom.geometryObjects
    geom = pin.GeometryModel()
    for obj, hull in zip(objects, scene.hulls, strict=True):
        geom.addGeometryObject(
            pin.GeometryObject(obj.name, obj.parentJoint, obj.parentFrame, obj.placement, hull)
        )
    table = geom.addGeometryObject(
        pin.GeometryObject(TABLE_NAME, 0, 0, scene.table_pose, scene.table)
    )
    checked = np.flatnonzero(np.isfinite(scene.required))
    for k in checked:
        a, b = (int(v) for v in scene.pairs[k])
        geom.addCollisionPair(pin.CollisionPair(a, table if b == TABLE else b))
    required = scene.required[checked].copy()
    required.flags.writeable = False
    return geom, table, required, tuple(scene.pair_links(int(k)) for k in checked)


class SceneChecker:
    """Does any pair of the planner's collision scene come closer than its required distance?

    Args:
        robot: the robot model (its reduced model places the hulls).
        surface: the surface the table box lies under.
        ik: the planner IK's settings (default :class:`~planner.ik.IKParams`):
            ``collision_margin`` (hull to table top [m]) and ``self_collision_margin``
            (hull to hull [m]) are the distances held.
    """

    def __init__(self, robot: RobotModel, surface: Surface, ik: IKParams | None = None) -> None:
        ik = IKParams() if ik is None else ik
        self.robot = robot
        self.ik = ik
        self.size = tuple(surface.size)
        sized = Surface(self.size, (0.0, 0.0, 0.0))  # the template's key: the table's size
        template, self.table_id, required, self._names = _template(
            robot, sized, ik.collision_margin, ik.self_collision_margin, ik.collision_tolerance
        )
        self.required = required
        self.geom = pin.GeometryModel(template)
        self.geom.geometryObjects[self.table_id].placement = scene_table(surface)
        self.data = robot.model.createData()
        self.geom_data = self.geom.createData()
        for request, d in zip(self.geom_data.collisionRequests, required.tolist(), strict=True):
            request.security_margin = d
        self.manager = getattr(pin, BROAD_PHASE)(robot.model, self.geom, self.geom_data)

    def move_table(self, surface: Surface) -> None:
        """Place the table under ``surface`` (of the size the checker was built for), where
        the planner's scene for ``surface`` places it."""
        if tuple(surface.size) != self.size:
            raise InvalidConfig("the collision checker was built for another size", field="surface")
        self.geom.geometryObjects[self.table_id].placement = scene_table(surface)

    @property
    def pairs(self) -> list[tuple[str, str]]:
        """The checked pairs, by link name (the table is ``"table"``)."""
        return list(self._names)

    def collides(self, q: np.ndarray) -> bool:
        """True when a pair is closer than its required distance at q (shape (nq,))."""
        return bool(pin.computeCollisions(self.robot.model, self.data, self.manager, q, True))

    def colliding_pairs(self, q: np.ndarray) -> list[tuple[str, str]]:
        """Every pair closer than its required distance at q, by link name (diagnostics)."""
        pin.computeCollisions(self.robot.model, self.data, self.geom, self.geom_data, q, False)
        results = self.geom_data.collisionResults
        return [self._names[i] for i, res in enumerate(results) if res.isCollision()]
