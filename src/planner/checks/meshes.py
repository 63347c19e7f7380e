"""Collision meshes of the URDF, placed by forward kinematics, and their distances.

The machinery of the clearance checks (:mod:`planner.checks.collision`, the table;
:mod:`planner.checks.self_collision`, the robot's body): the URDF's COLLISION geometry
rebuilt with ``pin.buildGeomFromUrdf`` on the full model, each mesh standing for its
convex hull (coal's ``Convex.convexHull``), cheap separating-axis lower bounds of a hull's
signed distance to a box, coal's GJK/EPA signed distance (with its normal), and the
meshes placed at every sample, the held ones once (:func:`place_meshes`). The search over
the samples is :mod:`planner.checks.minimum_search`.

Frames: ``T`` the frame of the box a hull is measured against (origin its centre, axes
its edges), ``G`` a mesh's own frame.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin

from ..errors import InvalidConfig
from ..urdf_file import package_dirs
from .item import CheckItem, judge
from .replay import Replay, captured_stderr, load_model

#: Mesh URIs of the form ``package://<name>/...``; the package folder's parent resolves them.
#: qhull options for the hulls: "Qt" triangulates the output facets.
_QHULL_OPTIONS = "Qt"


@dataclass(frozen=True)
class ArmMesh:
    """One collision mesh of a link (of the arm, or of the body for the self check).

    Attributes:
        link: name of the frame (link) that carries the mesh.
        joint: index of the Pinocchio joint the mesh moves with.
        placement: pose of the mesh frame G in that joint's frame.
        hull: the mesh's convex hull (coal), in G.
        vertices: the hull's vertices in G, shape (m, 3) [m].
        centre: centre of their bounding box in G, shape (3,) [m].
        extent: half extents of that box, shape (3,) [m].
        radius: radius of the sphere about ``centre`` that holds the hull [m].
        name: the URDF geometry object's name.
        shape: the URDF's own geometry (the mesh itself, or the primitive), in G.
    """

    link: str
    joint: int
    placement: pin.SE3
    hull: coal.Convex
    vertices: np.ndarray
    centre: np.ndarray
    extent: np.ndarray
    radius: float
    name: str
    shape: coal.CollisionGeometry


@functools.lru_cache(maxsize=8)
def collision_geometry(urdf: Path) -> pin.GeometryModel:
    """The URDF's COLLISION geometry on its full model (Pinocchio's messages kept off stderr).

    Raises:
        InvalidConfig: the URDF's collision meshes cannot be loaded.
    """
    model = load_model(urdf)
    with captured_stderr():
        try:
            return pin.buildGeomFromUrdf(
                model, str(urdf), pin.GeometryType.COLLISION, package_dirs=package_dirs(urdf)
            )
        except (ValueError, RuntimeError) as exc:
            error = " ".join(str(exc).split())
    raise InvalidConfig(
        f"cannot load the URDF's collision meshes: {error}", source=str(urdf), field="urdf"
    )


@functools.lru_cache(maxsize=8)
def link_meshes(urdf: Path) -> tuple[ArmMesh, ...]:
    """Every collision mesh of the URDF (any link), in the URDF's order, loaded once.

    Raises:
        InvalidConfig: the URDF's collision meshes cannot be loaded.
    """
    model = load_model(urdf)
    geometry = collision_geometry(urdf)
    meshes = []
    for obj in geometry.geometryObjects:
        shape = obj.geometry
        if isinstance(shape, coal.BVHModelBase):
            points = np.asarray(shape.vertices(), dtype=float)
            hull = coal.Convex.convexHull(list(points), False, _QHULL_OPTIONS)
        else:  # a convex or a primitive (box, cylinder, ...): coal measures it directly
            hull = shape
        vertices = _support_points(hull)
        lo, hi = vertices.min(axis=0), vertices.max(axis=0)
        centre, extent = 0.5 * (lo + hi), 0.5 * (hi - lo)
        radius = float(np.max(np.linalg.norm(vertices - centre, axis=1)))
        for array in (vertices, centre, extent):
            array.flags.writeable = False  # shared by every caller of the cache
        link = model.frames[obj.parentFrame].name
        meshes.append(
            ArmMesh(
                link,
                int(obj.parentJoint),
                obj.placement.copy(),
                hull,
                vertices,
                centre,
                extent,
                radius,
                obj.name,
                shape,
            )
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


def mesh_poses(
    replay: Replay, meshes: tuple[ArmMesh, ...], positions: np.ndarray, box: pin.SE3
) -> tuple[np.ndarray, np.ndarray]:
    """Poses of every mesh in a frame T for every sample.

    Args:
        replay: the plan's robot (held joints, base pose).
        meshes: the arm meshes.
        positions: unwrapped joint angles, shape (N, n) [rad]; all finite.
        box: world-from-T pose (the table box; the model root for the body).

    Returns:
        rotation: T-from-G rotations, shape (N, K, 3, 3).
        translation: mesh origins in T, shape (N, K, 3) [m].
    """
    joints = sorted({mesh.joint for mesh in meshes})
    column = [joints.index(mesh.joint) for mesh in meshes]
    world = replay.joint_placements(positions, joints)  # root-from-joint
    box_root = (box.inverse() * replay.world_from_root()).homogeneous
    placement = np.stack([mesh.placement.homogeneous for mesh in meshes])  # (K, 4, 4)
    pose = box_root @ world[:, column] @ placement  # (N, K, 4, 4): T-from-mesh
    rotation = pose[:, :, :3, :3]
    translation = pose[:, :, :3, 3]
    return rotation, translation


def box_bounds(
    meshes: tuple[ArmMesh, ...], rotation: np.ndarray, translation: np.ndarray, half: np.ndarray
) -> np.ndarray:
    """Coarse lower bounds of the signed hull-to-box distances, shape (N, K) [m].

    The separation along T's axes of each hull's bounding box in G (placed in T) from the
    box ``|x_i| <= half_i``: ``max_i (|c_i| - e_i - half_i)``, with c the box centre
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
    """Lower bounds of the signed hull-to-box distances, tighter than :func:`box_bounds`.

    The separation along T's axes of each hull's own bounding box in T from the box:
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
        if rows.size:
            bound[rows, j] = hull_bound(mesh, rotation[rows, j], translation[rows, j], half)
    return bound


def hull_bound(
    mesh: ArmMesh, rotation: np.ndarray, translation: np.ndarray, half: np.ndarray
) -> np.ndarray:
    """:func:`hull_bounds` of one mesh at n poses ((n, 3, 3), (n, 3)), shape (n,) [m]."""
    n = rotation.shape[0]
    # one (3n, 3) @ (3, m) product -> (n, 3, m): the hull's points in T less the origin
    points = (rotation.reshape(-1, 3) @ mesh.vertices.T).reshape(n, 3, -1)
    lo = points.min(axis=2) + translation
    hi = points.max(axis=2) + translation
    return np.maximum(lo - half, -hi - half).max(axis=1)


def signed_distance(
    mesh: ArmMesh, rotation: np.ndarray, translation: np.ndarray, table: coal.CollisionGeometry
) -> float:
    """coal's signed distance [m] of the mesh (pose in T) to ``table``, a shape at T's origin."""
    return distance_and_normal(mesh.hull, rotation, translation, table)[0]


def distance_and_normal(
    shape: coal.CollisionGeometry,
    rotation: np.ndarray,
    translation: np.ndarray,
    other: coal.CollisionGeometry,
) -> tuple[float, np.ndarray]:
    """coal's signed distance [m] of ``shape`` (posed in ``other``'s frame) to ``other``, and
    coal's normal from the first to the second, shape (3,), in that frame."""
    request, result = coal.DistanceRequest(), coal.DistanceResult()
    d = coal.distance(
        shape, coal.Transform3s(rotation, translation), other, coal.Transform3s(), request, result
    )
    return float(d), np.array(result.normal, dtype=float)


def mesh_distance(
    a: ArmMesh, rotation: np.ndarray, translation: np.ndarray, b: ArmMesh
) -> tuple[float, bool, np.ndarray]:
    """Signed distance [m] of two objects, ``a`` posed in ``b``'s frame G_b, whether it is
    the meshes' own distance, and coal's normal from ``a`` to ``b`` of the hulls, shape (3,).

    That of their hulls when those are apart (a lower bound of the meshes'); when the
    hulls overlap, the distance of the meshes themselves if those are apart (a hull's
    cavities: a link tucked into another's hollow), else the hulls' (negative:
    penetrating; it errs on the safe side).
    """
    hull, normal = distance_and_normal(a.hull, rotation, translation, b.hull)
    if hull >= 0 or (a.shape is a.hull and b.shape is b.hull):
        return hull, False, normal
    pose_a, pose_b = coal.Transform3s(rotation, translation), coal.Transform3s()
    request, result = coal.CollisionRequest(), coal.CollisionResult()
    if coal.collide(a.shape, pose_a, b.shape, pose_b, request, result):
        return hull, False, normal
    distance = coal.distance(
        a.shape, pose_a, b.shape, pose_b, coal.DistanceRequest(), coal.DistanceResult()
    )
    return float(distance), True, normal


@dataclass(frozen=True)
class PlacedMeshes:
    """Every mesh placed in a frame T at every sample, the held ones once.

    A mesh is held when its joint is in no trajectory joint's subtree: its pose is the
    same at every sample (:meth:`Replay.moving_joints`), so it is placed and measured once.

    Attributes:
        moving: indices of the moving meshes, shape (Km,).
        rotation, translation: their T-from-G poses, shapes (N, Km, 3, 3), (N, Km, 3).
        held: indices of the held meshes, shape (Kh,).
        held_rotation, held_translation: their poses, shapes (Kh, 3, 3), (Kh, 3).
    """

    moving: np.ndarray
    rotation: np.ndarray
    translation: np.ndarray
    held: np.ndarray
    held_rotation: np.ndarray
    held_translation: np.ndarray

    def pose(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """Mesh ``k``'s poses at every sample, (N, 3, 3), (N, 3) (views; read-only)."""
        n = self.rotation.shape[0]
        column = np.flatnonzero(self.moving == k)
        if column.size:
            return self.rotation[:, column[0]], self.translation[:, column[0]]
        c = int(np.flatnonzero(self.held == k)[0])
        return (
            np.broadcast_to(self.held_rotation[c], (n, 3, 3)),
            np.broadcast_to(self.held_translation[c], (n, 3)),
        )


def place_meshes(
    replay: Replay, meshes: tuple[ArmMesh, ...], positions: np.ndarray, box: pin.SE3
) -> PlacedMeshes:
    """:func:`mesh_poses` of the moving meshes, and of the held ones at the first sample."""
    moved = replay.moving_joints()
    moving = np.array([k for k, m in enumerate(meshes) if m.joint in moved], dtype=int)
    held = np.array([k for k, m in enumerate(meshes) if m.joint not in moved], dtype=int)
    if moving.size:
        rotation, translation = mesh_poses(replay, tuple(meshes[k] for k in moving), positions, box)
    else:  # no collision object moves with the plan's joints
        rotation, translation = (
            np.empty((positions.shape[0], 0, 3, 3)),
            np.empty((positions.shape[0], 0, 3)),
        )
    if held.size:
        r, t = mesh_poses(replay, tuple(meshes[k] for k in held), positions[:1], box)
        held_rotation, held_translation = r[0], t[0]
    else:
        held_rotation, held_translation = np.empty((0, 3, 3)), np.empty((0, 3))
    return PlacedMeshes(moving, rotation, translation, held, held_rotation, held_translation)


def clearance_item(
    name: str,
    best: float,
    penetration: float,
    sample: int,
    where: str,
    offending: set[int],
    note: str = "",
) -> CheckItem:
    """The item of a clearance check: value the minimum signed distance ``best`` [m] at
    ``sample``, passing when ``best >= -penetration`` [m].

    Args:
        where: the detail, with a ``{distance}`` placeholder that becomes e.g.
            ``"3.16 mm clear of"`` or ``"1.20 mm into"``: ``"sample 12 (t=0.1200 s),
            r_upper_arm_link {distance} torso_lift_link"``.
        offending: samples with a pair beyond the limit (counted in the detail).
        note: appended to the detail (e.g. skipped samples).
    """
    state = "into" if best < 0 else "clear of"
    detail = where.format(distance=f"{abs(best) * 1e3:.2f} mm {state}")
    if offending:
        detail += f"; {len(offending)} samples beyond {penetration * 1e3:.2f} mm"
    return judge(
        name, best, -penetration, unit="m", relation=">=", detail=detail + note, sample=sample
    )
