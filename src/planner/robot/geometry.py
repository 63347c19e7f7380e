"""The robot's collision geometry on its reduced arm model, and the SRDF's collision pairs.

The URDF's COLLISION geometry is loaded once on the full model (``pin.buildGeomFromUrdf``)
and re-attached to the *reduced*, world-placed model of a
:class:`~planner.robot.model.RobotModel`: every link keeps its frame by name in the
reduced model (held links hang from the universe, already at the base pose and at their
held joint values), so one forward kinematics of the arm joints places every object.

Self-collision pairs are every pair of geometry objects that the SRDF's
``<disable_collisions>`` leaves enabled (Pinocchio's ``removeCollisionPairs``, as MoveIt
reads the SRDF) and of which at least one object moves with the arm: a pair of two held
links keeps its distance for the whole plan. No link, joint or dimension of any robot is
named here.
"""

from __future__ import annotations

import functools
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import InvalidConfig
from ..frames import frame_id
from ..urdf_file import package_dirs
from .model import RobotModel
from .urdf import full_model

#: Mesh URIs of the form ``package://<name>/...``.


@functools.lru_cache(maxsize=8)
def _full_geometry(
    urdf: Path, srdf: Path
) -> tuple[pin.Model, pin.GeometryModel, frozenset[tuple[str, str]]]:
    """(full model, its collision geometry, the enabled pairs by object name), once per file."""
    full = full_model(urdf)
    try:
        geom = pin.buildGeomFromUrdf(
            full, str(urdf), pin.GeometryType.COLLISION, package_dirs=package_dirs(urdf)
        )
    except (RuntimeError, ValueError) as exc:
        raise InvalidConfig(
            f"cannot load the collision geometry: {str(exc).splitlines()[0]}",
            source=str(urdf),
            field="urdf",
        ) from None
    geom.addAllCollisionPairs()
    _check_srdf_links(full, srdf)
    try:
        pin.removeCollisionPairs(full, geom, str(srdf))
    except (RuntimeError, ValueError) as exc:
        raise InvalidConfig(
            f"Pinocchio cannot read the SRDF: {str(exc).splitlines()[0]}",
            source=str(srdf),
            field="srdf",
        ) from None
    objs = geom.geometryObjects
    enabled = frozenset((objs[p.first].name, objs[p.second].name) for p in geom.collisionPairs)
    return full, geom, enabled


def _check_srdf_links(full: pin.Model, srdf: Path) -> None:
    """Raise InvalidConfig when no ``<disable_collisions>`` of the SRDF names two links of
    the URDF: the SRDF of another robot (Pinocchio skips such pairs silently, and the
    robot's own adjacent links would then count as colliding). Pairs naming a link the
    URDF lacks are skipped when others name two of its links: a part of a robot's URDF
    with the whole robot's SRDF (example-robot-data's talos_left_arm.urdf and talos.srdf),
    as MoveIt takes them; a pair skipped only leaves two links checked."""
    try:
        root = ET.parse(srdf).getroot()
    except (ET.ParseError, OSError) as exc:
        raise InvalidConfig(
            f"cannot read the SRDF: {exc}", source=str(srdf), field="srdf"
        ) from None
    links = {f.name for f in full.frames if f.type == pin.FrameType.BODY}
    missing: tuple[str, str] | None = None
    for element in root.iter("disable_collisions"):
        absent = [k for k in ("link1", "link2") if element.get(k) not in links]
        if not absent:
            return  # a pair of this robot's: the others are of parts it does not have
        missing = missing or (absent[0], str(element.get(absent[0])))
    if missing is not None:
        key, name = missing
        raise InvalidConfig(
            f"<disable_collisions {key}={name!r}> names a link the URDF does not have, and "
            "no pair names two of its links (the SRDF of another robot?)",
            source=str(srdf),
            field="srdf",
        )


def robot_full_model(robot: RobotModel) -> pin.Model:
    """The full, unreduced Pinocchio model of ``robot``'s URDF (cached; never mutate it)."""
    return full_model(robot.urdf_path)


@dataclass(frozen=True, eq=False)
class RobotGeometry:
    """The collision objects of a robot on its reduced model, and its self-collision pairs.

    Attributes:
        model: the reduced, world-placed model (``RobotModel.model``).
        geom: one geometry object per URDF collision element, attached to ``model``.
        links: the link (frame) name of each object, in ``geom`` order.
        moving: True for objects that move with the arm joints, shape (n_objects,).
        self_pairs: the SRDF-enabled pairs (object indices, first < second) of which at
            least one object moves.
    """

    model: pin.Model
    geom: pin.GeometryModel
    links: tuple[str, ...]
    moving: np.ndarray
    self_pairs: tuple[tuple[int, int], ...]

    @property
    def moving_ids(self) -> tuple[int, ...]:
        """Indices of the objects that move with the arm."""
        return tuple(int(i) for i in np.flatnonzero(self.moving))


@functools.lru_cache(maxsize=8)
def robot_geometry(robot: RobotModel) -> RobotGeometry:
    """The collision geometry of ``robot`` (cached per model object).

    Raises:
        InvalidConfig: the geometry or the SRDF cannot be read, no object moves with the
            arm, or the SRDF leaves no self-collision pair: naming the robot file.
    """
    full, full_geom, enabled = _full_geometry(robot.urdf_path, robot.srdf_path)
    model = robot.model
    geom = pin.GeometryModel()
    links: list[str] = []
    moving: list[bool] = []
    for g in full_geom.geometryObjects:
        link = full.frames[g.parentFrame].name
        if not model.existFrame(link):
            continue
        fid = frame_id(model, link)
        frame = model.frames[fid]
        local = full.frames[g.parentFrame].placement.inverse() * g.placement
        geom.addGeometryObject(
            pin.GeometryObject(g.name, frame.parentJoint, fid, frame.placement * local, g.geometry)
        )
        links.append(link)
        moving.append(frame.parentJoint != 0)
    names = [g.name for g in geom.geometryObjects]
    index = {n: i for i, n in enumerate(names)}
    pairs = sorted(
        (min(index[a], index[b]), max(index[a], index[b]))
        for a, b in enabled
        if a in index and b in index and (moving[index[a]] or moving[index[b]])
    )
    if not any(moving):
        raise InvalidConfig(
            "no collision geometry moves with the arm joints", source=robot.source, field="urdf"
        )
    if not pairs:
        raise InvalidConfig(
            f"the SRDF {robot.srdf_path} leaves no self-collision pair enabled",
            source=robot.source,
            field="srdf",
        )
    return RobotGeometry(
        model=model,
        geom=geom,
        links=tuple(links),
        moving=np.array(moving),
        self_pairs=tuple(pairs),
    )
