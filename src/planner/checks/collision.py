"""Clearance of the arm's collision meshes from the table, on the full URDF model.

The check rebuilds the robot's COLLISION geometry from the URDF a plan names
(``pin.buildGeomFromUrdf``), places every mesh of the moving arm (the links whose frame
name starts with the arm's side prefix, ``r_`` for the PR2's right arm: shoulder to finger
tips) by forward kinematics of each sample, and measures with coal the signed distance of
each mesh to the table.

Notation: N samples, K arm meshes. Frames: ``W`` world, ``T`` the table box (axes the
surface frame's, :func:`planner.checks.contact.surface_rotation`; origin its centre),
``G`` a mesh's own frame.

The table is a box whose top face is the plan's surface rectangle and which extends
``table_depth`` below it along the normal. Each mesh stands for its convex hull (coal's
``Convex.convexHull``): the hull contains the mesh and has the same lowest vertex, so
above the table top the distance is the mesh's own, and elsewhere it errs on the safe side.

Every sample is checked. Two broad phases bound each (sample, mesh) pair's signed distance
from below by a separating-axis test on the table box's three axes: first the bounding
box of the hull in its own frame (:func:`box_bounds`, cheap for all N K pairs), then, for
the pairs that bound leaves near the table, the hull's vertices (:func:`hull_bounds`;
exact when the nearest features are a box face and a hull vertex or face, i.e. a link over
the table top). coal's GJK/EPA then measures pairs in increasing order of their bound
until the bound exceeds the smallest distance found, plus every pair whose bound is below
the limit (to count the offending samples). A plan that stays clear costs a few exact
calls.
"""

from __future__ import annotations

import functools
import math
import os
import re
from dataclasses import dataclass
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin

from ..errors import InvalidConfig
from .contact import surface_rotation
from .item import CheckItem, judge
from .plan_file import PlanData
from .replay import Replay, load_model, resolve_urdf

#: Mesh URIs of the form ``package://<name>/...``; the package folder's parent resolves them.
_PACKAGE_URI = re.compile(r"package://([^/\"'\s]+)/")
#: qhull options for the hulls: "Qt" triangulates the output facets.
_QHULL_OPTIONS = "Qt"


@dataclass(frozen=True)
class ArmMesh:
    """One collision mesh of the arm.

    Attributes:
        link: name of the frame (link) that carries the mesh.
        joint: index of the Pinocchio joint the mesh moves with.
        placement: pose of the mesh frame G in that joint's frame.
        hull: the mesh's convex hull (coal), in G.
        vertices: the hull's vertices in G, shape (m, 3) [m].
        centre: centre of their bounding box in G, shape (3,) [m].
        extent: half extents of that box, shape (3,) [m].
    """

    link: str
    joint: int
    placement: pin.SE3
    hull: coal.Convex
    vertices: np.ndarray
    centre: np.ndarray
    extent: np.ndarray


def package_dirs(urdf: Path) -> list[str]:
    """Folders that ``package://`` mesh URIs of ``urdf`` resolve against.

    For each package the URDF names, the nearest ancestor of the URDF holding a folder of
    that name. A URDF without package URIs gets its own folder (relative mesh paths).

    Raises:
        InvalidConfig: no ancestor of the URDF holds a package it names.
    """
    folders: list[str] = []
    for name in sorted(set(_PACKAGE_URI.findall(urdf.read_text(encoding="utf-8")))):
        found = next((p for p in urdf.parents if (p / name).is_dir()), None)
        if found is None:
            raise InvalidConfig(
                f"no ancestor of the URDF holds the mesh package '{name}'",
                source=str(urdf),
                field="robot.urdf",
            )
        folders.append(str(found))
    return folders or [str(urdf.parent)]


def side_prefix(plan: PlanData) -> str:
    """The arm's side prefix (``"r_"``): the joint names' common prefix up to its last ``_``.

    Raises:
        InvalidConfig: the joint names share no such prefix.
    """
    common = os.path.commonprefix(list(plan.joint_names))
    prefix = common[: common.rfind("_") + 1]
    if not prefix:
        raise InvalidConfig(
            "the joint names share no side prefix (such as 'r_') naming the arm's links",
            source=plan.source,
            field="joint_names",
        )
    return prefix


@functools.lru_cache(maxsize=8)
def arm_meshes(urdf: Path, prefix: str) -> tuple[ArmMesh, ...]:
    """The collision meshes of the links whose name starts with ``prefix``, loaded once.

    Raises:
        InvalidConfig: the URDF has no collision mesh on such a link.
    """
    model = load_model(urdf)
    try:
        geometry = pin.buildGeomFromUrdf(
            model, str(urdf), pin.GeometryType.COLLISION, package_dirs=package_dirs(urdf)
        )
    except (ValueError, RuntimeError) as exc:
        raise InvalidConfig(
            f"cannot load the URDF's collision meshes: {exc}", source=str(urdf), field="robot.urdf"
        ) from exc
    meshes = []
    for obj in geometry.geometryObjects:
        link = model.frames[obj.parentFrame].name
        if not link.startswith(prefix):
            continue
        shape = obj.geometry
        if isinstance(shape, coal.BVHModelBase):
            points = np.asarray(shape.vertices(), dtype=float)
            hull = coal.Convex.convexHull(list(points), False, _QHULL_OPTIONS)
        else:  # a convex or a primitive (box, cylinder, ...): coal measures it directly
            hull = shape
        vertices = _support_points(hull)
        lo, hi = vertices.min(axis=0), vertices.max(axis=0)
        centre, extent = 0.5 * (lo + hi), 0.5 * (hi - lo)
        for array in (vertices, centre, extent):
            array.flags.writeable = False  # shared by every caller of the cache
        meshes.append(
            ArmMesh(
                link,
                int(obj.parentJoint),
                obj.placement.copy(),
                hull,
                vertices,
                centre,
                extent,
            )
        )
    if not meshes:
        raise InvalidConfig(
            f"the URDF has no collision geometry on links named '{prefix}*'",
            source=str(urdf),
            field="robot.urdf",
        )
    return tuple(meshes)


def _support_points(shape: coal.CollisionGeometry) -> np.ndarray:
    """Points whose bounding box contains ``shape``, shape (m, 3) [m], in its own frame."""
    if isinstance(shape, coal.ConvexBase):
        return np.asarray(shape.points(), dtype=float)
    shape.computeLocalAABB()
    box = shape.aabb_local
    lo, hi = np.asarray(box.min_, dtype=float), np.asarray(box.max_, dtype=float)
    corners = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)], dtype=float)
    return lo + corners * (hi - lo)


def table_box(plan: PlanData, depth: float) -> tuple[np.ndarray, pin.SE3]:
    """The table: (half extents, shape (3,) [m]; world-from-box pose T).

    The box's top face is the surface rectangle; it extends ``depth`` [m] below it.
    """
    rotation = surface_rotation(plan)
    length, width = (float(v) for v in plan.surface_size)
    centre = plan.surface_origin + rotation @ np.array([0.5 * length, 0.5 * width, -0.5 * depth])
    return np.array([0.5 * length, 0.5 * width, 0.5 * depth]), pin.SE3(rotation, centre)


def mesh_poses(
    replay: Replay, meshes: tuple[ArmMesh, ...], positions: np.ndarray, box: pin.SE3
) -> tuple[np.ndarray, np.ndarray]:
    """Poses of every mesh in the table frame T for every sample.

    Args:
        replay: the plan's robot (held joints, base pose).
        meshes: the arm meshes.
        positions: unwrapped joint angles, shape (N, n) [rad]; all finite.
        box: world-from-table pose.

    Returns:
        rotation: T-from-G rotations, shape (N, K, 3, 3).
        translation: mesh origins in T, shape (N, K, 3) [m].
    """
    model = replay.model
    data = model.createData()
    joints = sorted({mesh.joint for mesh in meshes})
    column = [joints.index(mesh.joint) for mesh in meshes]
    world = np.empty((positions.shape[0], len(joints), 4, 4))  # root-from-joint
    for i, angles in enumerate(positions):
        pin.forwardKinematics(model, data, replay.configuration(angles))
        for c, joint in enumerate(joints):
            world[i, c] = data.oMi[joint].homogeneous
    box_root = (box.inverse() * replay.world_from_root()).homogeneous
    placement = np.stack([mesh.placement.homogeneous for mesh in meshes])  # (K, 4, 4)
    pose = box_root @ world[:, column] @ placement  # (N, K, 4, 4): table-from-mesh
    rotation = pose[:, :, :3, :3]
    translation = pose[:, :, :3, 3]
    return rotation, translation


def box_bounds(
    meshes: tuple[ArmMesh, ...], rotation: np.ndarray, translation: np.ndarray, half: np.ndarray
) -> np.ndarray:
    """Coarse lower bounds of the signed mesh-to-table distances, shape (N, K) [m].

    The separation along T's axes of each hull's bounding box in G (placed in T) from the
    table box ``|x_i| <= half_i``: ``max_i (|c_i| - e_i - half_i)``, with c the box centre
    in T and e its half extents projected on T's axes.
    """
    centre = np.stack([mesh.centre for mesh in meshes])  # (K, 3)
    extent = np.stack([mesh.extent for mesh in meshes])
    c = np.einsum("nkij,kj->nki", rotation, centre) + translation
    e = np.einsum("nkij,kj->nki", np.abs(rotation), extent)
    return (np.abs(c) - e - half).max(axis=2)


def hull_bounds(
    meshes: tuple[ArmMesh, ...],
    rotation: np.ndarray,
    translation: np.ndarray,
    half: np.ndarray,
    pairs: np.ndarray,
) -> np.ndarray:
    """Lower bounds of the signed mesh-to-table distances, tighter than :func:`box_bounds`.

    The separation along T's axes of each hull's own bounding box in T from the table box:
    ``max_i max(lo_i - half_i, -hi_i - half_i)``, lo and hi the extremes of the hull's
    vertices in T.

    Args:
        pairs: which (sample, mesh) pairs to bound, shape (N, K) bool.

    Returns:
        shape (N, K) [m]; -inf where ``pairs`` is False.
    """
    bound = np.full(pairs.shape, -np.inf)
    for j, mesh in enumerate(meshes):
        rows = np.flatnonzero(pairs[:, j])
        if rows.size == 0:
            continue
        # one (3n, 3) @ (3, m) product -> (n, 3, m): the hull's points in T less the origin
        points = (rotation[rows, j].reshape(-1, 3) @ mesh.vertices.T).reshape(rows.size, 3, -1)
        lo = points.min(axis=2) + translation[rows, j]
        hi = points.max(axis=2) + translation[rows, j]
        bound[rows, j] = np.maximum(lo - half, -hi - half).max(axis=1)
    return bound


def signed_distance(
    mesh: ArmMesh, rotation: np.ndarray, translation: np.ndarray, table: coal.Box
) -> float:
    """coal's signed distance [m] of the mesh (pose in T) to the table box at T's origin."""
    request, result = coal.DistanceRequest(), coal.DistanceResult()
    return float(
        coal.distance(
            mesh.hull,
            coal.Transform3s(rotation, translation),
            table,
            coal.Transform3s(),
            request,
            result,
        )
    )


def check_table_clearance(
    plan: PlanData, replay: Replay, depth: float, penetration: float
) -> CheckItem:
    """``table_clearance``: min signed distance of every arm mesh to the table, all samples.

    Args:
        plan: the plan.
        replay: its robot.
        depth: the table box extends this far below the surface [m].
        penetration: largest penetration accepted [m]; the check passes when the minimum
            signed distance is ``>= -penetration``.

    Returns:
        The item: value the minimum signed distance [m] (negative: into the table), limit
        ``-penetration``, the worst sample, its link and the count of offending samples.

    Raises:
        InvalidConfig: ``depth`` is not a positive length or ``penetration`` not a
            non-negative one; the joint names share no side prefix; the URDF's collision
            meshes cannot be loaded or none is on the arm.
    """
    if not (math.isfinite(depth) and depth > 0.0):
        raise InvalidConfig(f"must be a positive length [m], got {depth!r}", field="table_depth")
    if not (math.isfinite(penetration) and penetration >= 0.0):
        raise InvalidConfig(
            f"must be a non-negative length [m], got {penetration!r}", field="table_penetration"
        )
    urdf = resolve_urdf(plan.urdf, plan.folder, plan.source)
    meshes = arm_meshes(urdf, side_prefix(plan))
    finite = np.all(np.isfinite(plan.positions), axis=1)
    rows = np.flatnonzero(finite)
    skipped = plan.positions.shape[0] - rows.size
    note = f"; {skipped} non-finite samples not replayed" if skipped else ""
    limit = -penetration
    if rows.size == 0:
        return judge("table_clearance", np.nan, limit, unit="m", relation=">=", detail=note[2:])
    half, box = table_box(plan, depth)
    table = coal.Box(*(2.0 * half))
    rotation, translation = mesh_poses(replay, meshes, plan.positions[rows], box)
    bound = box_bounds(meshes, rotation, translation, half)
    # the exact distance of the coarsely nearest pair bounds the minimum from above: only
    # pairs whose coarse bound is below it (or below the limit) can matter
    s, j = np.unravel_index(np.argmin(bound), bound.shape)
    best, where = signed_distance(meshes[j], rotation[s, j], translation[s, j], table), (s, j)
    near = bound < max(best, limit)
    bound[near] = np.maximum(
        bound[near], hull_bounds(meshes, rotation, translation, half, near)[near]
    )
    offending: set[int] = {int(s)} if best < limit else set()
    for flat in np.argsort(bound, axis=None, kind="stable"):
        s, j = np.unravel_index(flat, bound.shape)
        if bound[s, j] >= best and bound[s, j] >= limit:
            break
        d = signed_distance(meshes[j], rotation[s, j], translation[s, j], table)
        if d < limit:
            offending.add(int(s))
        if d < best:
            best, where = d, (s, j)
    s, j = (int(v) for v in where)
    sample = int(rows[s])
    state = "into" if best < 0 else "clear of"
    detail = (
        f"sample {sample} (t={plan.time[sample]:.4f} s), {meshes[j].link}: "
        f"{abs(best) * 1e3:.2f} mm {state} the table"
    )
    if offending:
        detail += f"; {len(offending)} samples beyond {penetration * 1e3:.2f} mm"
    return judge(
        "table_clearance",
        best,
        limit,
        unit="m",
        relation=">=",
        detail=detail + note,
        sample=sample,
    )
