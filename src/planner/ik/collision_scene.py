"""The planning scene: the arm's collision hulls, the table under the surface, their distances.

Objects are the robot's URDF COLLISION objects on its reduced model
(:func:`planner.robot.robot_geometry`), each taken as its convex hull (coal's
``Convex.convexHull``: the hull contains the mesh, so a distance kept by the hull is kept
by the mesh, and hull distances are what GJK/EPA measures fast and signed), plus the
table: the box of :func:`planner.reach.collision.table_placement` under the surface
rectangle, built with ``clearance = 0`` so that its top face is the surface plane (the
margin is the planner's own, :attr:`IKParams.collision_margin`). The tool is not in the
URDF and is not an object: its contact point is on the surface by design.

Pairs: every moving object vs the table; the SRDF's self pairs (``self_pairs``: at least
one object moves); and every moving object vs every held one (the body: base, torso,
head, a tucked arm), which the SRDF may disable as "Never" in collision: that was
sampled on the meshes without a margin, and says nothing about keeping one (the PR2's
SRDF disables ``r_upper_arm_link`` / ``torso_lift_link``, whose hulls meet at a base
yaw of 0.5 rad). Pairs in contact at rest are then dropped (see :class:`CollisionScene`).
Held objects never meet the table here: their distance cannot change over a plan.

Notation: ``q`` a configuration of the reduced model, shape (nq,); ``dq`` a joint step
in its tangent space, shape (nv,) [rad]. For a pair (a, b) at signed distance ``d`` [m]
with witness points ``p_a`` on a and ``p_b`` on b and the unit normal ``n`` from a to b,
``d`` changes to first order by ``n . (J_b(p_b) - J_a(p_a)) dq``, where ``J_x(p)`` is the
linear Jacobian of the point ``p`` fixed to x's joint (the table's is zero).

Broad phase: each object has a bounding sphere (centre and radius of its hull's
vertices in its own frame). Since a signed distance is 1-Lipschitz, the centres'
distance minus both radii (for the table: the centre's signed distance to the box minus
the radius) bounds the pair's distance from below; only pairs whose bound is below the
query's ``activation`` distance go to coal. Before the spheres, each pair's last bound or
distance less its motion bound (:meth:`CollisionScene._pair_weights`) skips pairs that
cannot have come near without any kinematics; the few pairs left (usually) are bounded
and measured one at a time, and a pair measured below its threshold at its last query
goes to coal without its sphere bound (which would not have stopped it: the PR2's upper
arm and torso hulls, within 5 cm all along a plan). A query answers the pairs whose coal
distance is below the threshold: the broad phase decides only what is measured, never
what is answered (``tests/test_ik_broad_phase.py`` holds it to a brute force).
"""

from __future__ import annotations

import functools
import math
from typing import NamedTuple

import coal
import numpy as np
import pinocchio as pin

from extraction import Surface

from ..reach.collision import TABLE_NAME, CollisionParams, table_placement
from ..robot import RobotModel, robot_geometry
from .kinematics import JACOBIAN_FRAME

#: Qhull options of the hulls (``Qt``: triangulated output, as the plan check builds them).
QHULL_OPTIONS = "Qt"

#: The object index the table gets in a scene's pair arrays (the robot's are 0..K-1).
TABLE = -1

#: Pairs a query bounds one by one; more get every sphere centre at once [-].
SMALL_CHECK = 8


class Proximity(NamedTuple):
    """The pairs of one query whose bound fell below its activation distance, measured
    (a named tuple: made at every query).

    Attributes:
        pair: indices into :attr:`CollisionScene.pairs`, shape (P,), by distance ascending.
        distance: signed distances [m], shape (P,) (negative: the hulls overlap).
        point_a, point_b: world witness points on the pair's first and second object,
            shape (P, 3) [m].
        normal: unit normals from a to b in the world, shape (P, 3).
    """

    pair: np.ndarray
    distance: np.ndarray
    point_a: np.ndarray
    point_b: np.ndarray
    normal: np.ndarray

    @property
    def minimum(self) -> float:
        """The smallest measured distance [m], +inf when no pair was measured."""
        return float(self.distance[0]) if self.distance.size else float("inf")


#: The answer of a query with no pair close.
_EMPTY = Proximity(np.zeros(0, int), np.zeros(0), *(np.zeros((0, 3)),) * 3)
for _a in (_EMPTY.pair, _EMPTY.distance, _EMPTY.point_a, _EMPTY.point_b, _EMPTY.normal):
    _a.flags.writeable = False


@functools.lru_cache(maxsize=8)
def _hulls(robot: RobotModel) -> tuple[tuple[coal.CollisionGeometry, ...], np.ndarray, np.ndarray]:
    """(hull per object, sphere centres (K, 3) in the object frame [m], radii (K,) [m])."""
    geometry = robot_geometry(robot)
    hulls, centres, radii = [], [], []
    for obj in geometry.geom.geometryObjects:
        shape = obj.geometry
        if isinstance(shape, coal.BVHModelBase):
            vertices = np.asarray(shape.vertices(), dtype=float)
            shape = coal.Convex.convexHull(list(vertices), False, QHULL_OPTIONS)
        else:
            vertices = _shape_vertices(shape)
        lo, hi = vertices.min(axis=0), vertices.max(axis=0)
        centre = 0.5 * (lo + hi)
        hulls.append(shape)
        centres.append(centre)
        radii.append(float(np.max(np.linalg.norm(vertices - centre, axis=1))))
    return tuple(hulls), np.array(centres), np.array(radii)


def _shape_vertices(shape: coal.CollisionGeometry) -> np.ndarray:
    """Corners of the local axis-aligned bounding box of a primitive shape, shape (8, 3) [m]."""
    shape.computeLocalAABB()
    box = shape.aabb_local
    lo, hi = np.asarray(box.min_), np.asarray(box.max_)
    return np.array(
        [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
    )


class CollisionScene:
    """Distances, witness points and distance Jacobians of the arm's collision pairs.

    The distance each pair must keep, :attr:`required` (shape (n_pairs,) [m]), is
    ``margin`` from the table and ``self_margin`` between two links, except that a self
    pair closer than ``self_margin`` at the robot's rest pose is "in contact by default"
    (as MoveIt's setup assistant disables pairs in collision in the default pose) and is
    not a planning pair (``-inf``): every plan starts and ends there (the UR5's
    ``base_link`` / ``upper_arm_link`` at the shoulder). :attr:`excluded` lists them.

    Not planning pairs either (:attr:`one_joint`): an object on the arm's first joint
    against a held object, whose distance is a function of that one angle. On the PR2 the
    tucked left forearm, wrist, palm and fingers lie in the concave side of the right
    shoulder-pan link, whose hull they enter by up to 2 cm at rest and 14 mm at the pan
    angles of ordinary plans, while the meshes stay 8 mm apart or more; the plan check
    measures such pairs.

    Args:
        robot: the robot model (its reduced model places the objects).
        surface: the surface the table box lies under, or ``None`` (self pairs only).
        margin: the distance every link keeps from the table [m]
            (``IKParams.collision_margin``).
        self_margin: the distance two links keep [m] (``IKParams.self_collision_margin``;
            default ``margin``).
        tolerance: accepted violation of a required distance [m]
            (``IKParams.collision_tolerance``; the timing's collision hook reads it).
        table_thickness: thickness of the table box [m]
            (``planner.reach.collision.CollisionParams.table_thickness`` by default).
    """

    def __init__(
        self,
        robot: RobotModel,
        surface: Surface | None,
        margin: float,
        tolerance: float = 0.0,
        table_thickness: float = CollisionParams.table_thickness,
        self_margin: float | None = None,
    ) -> None:
        self.robot = robot
        geometry = robot_geometry(robot)
        self.model = geometry.model
        self.data = self.model.createData()
        self._omi = self.data.oMi  # the joint poses' container (one proxy, kept)
        objects = geometry.geom.geometryObjects
        self.hulls, self._centre, self._radius = _hulls(robot)
        self.joint = np.array([o.parentJoint for o in objects], dtype=int)
        self.placement = [o.placement for o in objects]
        self.links: tuple[str, ...] = geometry.links
        pairs = {(int(a), int(b)) for a, b in geometry.self_pairs}
        held = np.flatnonzero(~geometry.moving)
        pairs |= {(min(i, j), max(i, j)) for i in geometry.moving_ids for j in held}
        # One-joint pairs: an object on the arm's first joint (whose parent is the world)
        # against a held object. Their distance is a function of that one angle, which
        # also aims the whole arm: the tracking has no redundancy to keep it.
        first = {i for i in geometry.moving_ids if self.model.parents[int(self.joint[i])] == 0}
        self.one_joint = sorted(
            (a, b) for a, b in pairs if (a in first and b in held) or (b in first and a in held)
        )
        pairs = sorted(pairs - set(self.one_joint))
        self.table: coal.Box | None = None
        if surface is not None:
            half, self.table_pose = table_placement(
                surface, CollisionParams(table_thickness=table_thickness, clearance=0.0)
            )
            self.table = coal.Box(*(2.0 * half))
            self._table_half = half
            self._half_list = [float(v) for v in half]
            self._table_rt = (
                self.table_pose.rotation.tolist(),
                self.table_pose.translation.tolist(),
            )
            pairs += [(i, TABLE) for i in geometry.moving_ids]
        #: (first, second) object index per pair; ``TABLE`` (-1) is the table.
        self.pairs = np.array(pairs, dtype=int).reshape(-1, 2)
        used = [int(i) for i in np.unique(self.pairs[self.pairs >= 0])]
        self._moving = np.array([i for i in used if self.joint[i] != 0], dtype=int)
        # Joints of the moving objects, and each object's sphere centre in its joint frame.
        self._joints = [int(j) for j in np.unique(self.joint[self._moving])]
        self._moving_joint = np.searchsorted(self._joints, self.joint[self._moving])
        self._moving_centre = np.array(
            [self.placement[i].act(self._centre[i]) for i in self._moving]
        ).reshape(-1, 3)
        self._placed: dict[int, pin.SE3] | None = None
        self._centred = False  # the moving objects' centres are made at a place
        self._request = coal.DistanceRequest()
        self._result = coal.DistanceResult()
        # Held objects hang from the universe: their poses and sphere centres are fixed.
        self._centres = np.array(
            [p.placement.act(c) for p, c in zip(objects, self._centre, strict=True)]
        ).reshape(-1, 3)
        #: The configuration of the last :meth:`place` (nq,).
        self.q = np.zeros(self.model.nq)
        # Motion bound: a pair's distance changes by at most w_k . |dtheta| [m].
        # (nv, n_pairs): joint-major, so the motion bound runs along the pairs
        #: Per pair, per joint: a bound on how fast the pair's distance changes [m/rad]
        #: (:meth:`_pair_weights`), shape (n_pairs, nv).
        self.motion_weights = self._pair_weights()
        self._weights = np.ascontiguousarray(self.motion_weights.T)
        #: Per pair, per joint: bounds of the distance gradient's entries [m/rad].
        self.gradient_weights = self._gradient_weights()
        self._cont = np.array([self.model.joints[j].nq == 2 for j in range(1, self.model.njoints)])
        self._iq = np.array([self.model.joints[j].idx_q for j in range(1, self.model.njoints)])
        # the continuous joints' (cos, sin) entries of q (:meth:`_angles`)
        self._iq_cos = self._iq[self._cont]
        self._iq_sin = self._iq_cos + 1
        # Per pair: the angles of its last bound (or distance) and that bound [m]; a base
        # of -inf (never measured) makes the pair's motion bound -inf. The anchors are
        # joint-major (nv, n_pairs), as the weights; ``_motion`` is the bound's buffer.
        self._anchor = np.zeros((self.model.nv, len(self.pairs)))
        self._motion = np.empty((self.model.nv, len(self.pairs)))
        self._base = np.full(len(self.pairs), -np.inf)
        # Pairs whose last measured distance was below their threshold (the few-pairs
        # path measures them without a sphere bound first, which would not stop them).
        self._near: set[int] = set()
        # Sphere centres in their joint frames and radii, per object (for the per-pair path);
        # the held objects' world centres as floats.
        self._local_centre = [self.placement[i].act(self._centre[i]) for i in range(len(objects))]
        self._held_centre = {
            i: self._centres[i].tolist() for i in range(len(objects)) if self.joint[i] == 0
        }
        self._pair_list = [(int(a), int(b)) for a, b in self.pairs]
        self._radius_list = [float(r) for r in self._radius]
        self._jacobians_at: np.ndarray | None = None
        self.margin = float(margin)
        #: Accepted violation of a required distance [m] (a timing collision hook's).
        self.tolerance = float(tolerance)
        self.required = np.zeros(len(self.pairs))
        self.self_margin = self.margin if self_margin is None else float(self_margin)
        table = self.pairs[:, 1] == TABLE
        self.at_rest = np.where(table, self.margin, self.self_margin)
        rest = self.query(robot.to_config(robot.rest), max(self.margin, self.self_margin))
        for k, d in zip(rest.pair, rest.distance, strict=True):
            if not table[k] and d < self.self_margin:
                self.at_rest[k] = -np.inf  # in contact by default: not a planning pair
        self.required[:] = self.at_rest

    @property
    def excluded(self) -> list[tuple[str, str]]:
        """The self pairs in contact by default at rest (not planning pairs), by link."""
        return [self.pair_links(int(k)) for k in np.flatnonzero(np.isneginf(self.at_rest))]

    def pair_links(self, k: int) -> tuple[str, str]:
        """The link names of pair ``k`` (the table is ``"table"``)."""
        a, b = (int(v) for v in self.pairs[k])
        return self.links[a], TABLE_NAME if b == TABLE else self.links[b]

    def place(self, q: np.ndarray) -> None:
        """Forward kinematics at q (shape (nq,)): the moving objects' sphere centres.

        An object's pose for coal is made when a pair of it is measured (:meth:`pose`).
        """
        self._kinematics(q)
        self._all_centres()

    def _all_centres(self) -> None:
        """Every moving object's sphere centre at the placed kinematics (world) [m]."""
        self._centred = True
        omi = self._omi
        rot = np.array([omi[j].rotation for j in self._joints])
        pos = np.array([omi[j].translation for j in self._joints])
        local = self._moving_centre
        self._centres[self._moving] = (
            np.einsum("kij,kj->ki", rot[self._moving_joint], local) + pos[self._moving_joint]
        )

    def pose(self, obj: int) -> pin.SE3:
        """World pose of object ``obj`` at the placed q (moving objects made on demand)."""
        if self.joint[obj] == 0:
            return self.placement[obj]
        if self._placed is None:
            self._placed = {}
        pose = self._placed.get(obj)
        if pose is None:
            pose = self._omi[int(self.joint[obj])] * self.placement[obj]
            self._placed[obj] = pose
        return pose

    def bounds(self, pairs: np.ndarray | None = None) -> np.ndarray:
        """Lower bounds of the pairs' signed distances at the placed q [m].

        ``pairs``: indices into :attr:`pairs` (default all); the answer has their shape.
        """
        if not self._centred:
            self._all_centres()
        idx = np.arange(len(self.pairs)) if pairs is None else np.asarray(pairs, dtype=int)
        a, b = self.pairs[idx, 0], self.pairs[idx, 1]
        centres = self._centres
        out = np.empty(idx.size)
        table = b == TABLE
        robot = ~table
        diff = centres[a[robot]] - centres[b[robot]]
        out[robot] = (
            np.sqrt(np.einsum("ij,ij->i", diff, diff))
            - self._radius[a[robot]]
            - self._radius[b[robot]]
        )
        if np.any(table):
            ia = a[table]
            local = (centres[ia] - self.table_pose.translation) @ self.table_pose.rotation
            excess = np.abs(local) - self._table_half
            outside = np.sqrt(np.einsum("ij,ij->i", *(2 * (np.maximum(excess, 0.0),))))
            inside = np.minimum(np.max(excess, axis=1), 0.0)
            out[table] = outside + inside - self._radius[ia]
        return out

    def _measure(self, k: int) -> float:
        """Coal's signed distance of pair ``k`` [m]; witnesses and normal in ``_result``."""
        a, b = self._pair_list[k]
        res = self._result
        res.clear()
        if b == TABLE:
            shape_b, pose_b = self.table, self.table_pose
        else:
            shape_b, pose_b = self.hulls[b], self.pose(b)
        d = coal.distance(self.hulls[a], self.pose(a), shape_b, pose_b, self._request, res)
        return float(d)

    def distance(self, k: int) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
        """(signed distance [m], witness on a (3,), witness on b (3,), normal a->b (3,))."""
        d = self._measure(k)
        res = self._result
        return (
            d,
            np.array(res.getNearestPoint1()),
            np.array(res.getNearestPoint2()),
            np.array(res.normal),
        )

    def _pair_weights(self) -> np.ndarray:
        """Per pair, per joint: a bound on how fast the pair's distance changes [m/rad].

        A rotation of joint j by ``a`` moves a point of an object downstream of it by at
        most ``a`` times its distance from the joint's axis, which is at most the sum of
        the joint placements' offsets from j to the object's joint plus the object's
        sphere (centre offset and radius). A joint that moves both objects of a pair moves
        them as one rigid body and leaves their distance as it is: its weight is 0 (the
        change from one configuration to another, made one joint at a time, is bounded
        joint by joint). Shape (n_pairs, nv); only revolute joints.
        """
        w_obj, moves, a, b = self._object_weights()
        return np.where(moves[a] & moves[b], 0.0, w_obj[a] + w_obj[b])

    def _gradient_weights(self) -> np.ndarray:
        """Per pair, per joint: a bound on the distance gradient's entry [m/rad],
        ``|n . (J_b(p_b) - J_a(p_a))|_j``: the witness points lie in the objects' spheres,
        each moved by joint j at most its weight of :meth:`_pair_weights` (not zeroed
        where the joint moves both: the two witnesses move apart sideways). Shape
        (n_pairs, nv); only revolute joints."""
        w_obj, _, a, b = self._object_weights()
        return w_obj[a] + w_obj[b]

    def _object_weights(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(weight per object and joint (K + 1, nv) [m/rad], moved per object and joint
        (K + 1, nv), first and second object row per pair (n_pairs,)); row K: the table."""
        model = self.model
        n_obj = len(self.placement)
        w_obj = np.zeros((n_obj + 1, model.nv))
        moves = np.zeros((n_obj + 1, model.nv), dtype=bool)
        for i in range(n_obj):
            joint = int(self.joint[i])
            reach = float(np.linalg.norm(self.placement[i].act(self._centre[i])))
            reach += float(self._radius[i])
            while joint != 0:
                w_obj[i, model.joints[joint].idx_v] = reach
                moves[i, model.joints[joint].idx_v] = True
                reach += float(np.linalg.norm(model.jointPlacements[joint].translation))
                joint = int(model.parents[joint])
        a, b = self.pairs[:, 0], np.where(self.pairs[:, 1] == TABLE, n_obj, self.pairs[:, 1])
        return w_obj, moves, a, b

    def _angles(self, q: np.ndarray) -> np.ndarray:
        """Joint angles of q, shape (nv,) [rad] (continuous joints from cos, sin)."""
        q = np.asarray(q, dtype=float)
        out = q[self._iq]
        if self._iq_cos.size:
            out[self._cont] = np.arctan2(q[self._iq_sin], q[self._iq_cos])
        return out

    def query(
        self,
        q: np.ndarray,
        activation: float,
        angles: np.ndarray | None = None,
        candidates: np.ndarray | None = None,
    ) -> Proximity:
        """Every pair whose signed distance at q is below ``required + activation`` [m].

        ``activation`` is an extra distance over each pair's required one [m], 0 for the
        exact check of :meth:`clearance`; the answer is sorted by distance ascending.
        ``angles``: q's joint angles (nv,) [rad] when the caller has them (unwrapped
        angles are fine: a continuous joint's unwrapped difference is never smaller than
        the rotation it makes, so the motion bound stays a bound).

        Only the exact (coal) distance decides which pairs are returned; the bounds only
        decide which pairs need not be measured, cheapest first: each pair's last bound
        or distance less its motion bound since then (no kinematics at all when no pair
        can be near), then the spheres at q (not for a pair measured near at its last
        query: coal at once). A pair whose bound is at or above its threshold has its
        distance there too, so no pair below it is ever left out.

        ``candidates``: the pairs (indices, ascending) that can be below their threshold
        when the caller's own bounds show every other at or above it; they take the
        place of the motion bounds.
        """
        threshold = self.required + activation
        if angles is None:
            angles = self._angles(q)
        if candidates is None:
            check = (self._motion_bounds(angles) < threshold).nonzero()[0]
        else:
            check = candidates
        if not check.size:
            return _EMPTY
        if check.size <= SMALL_CHECK:
            return self._query_few(q, activation, np.asarray(angles, dtype=float), check.tolist())
        self._kinematics(q)
        bound = self._sphere_bounds(check)
        self._anchor[:, check] = np.reshape(angles, (-1, 1))
        self._base[check] = bound
        near = check[bound < threshold[check]]
        if not near.size:
            return _EMPTY
        dist = np.empty(near.size)
        points = np.empty((3, near.size, 3))
        res = self._result
        for r, k in enumerate(near.tolist()):
            dist[r] = self._measure(k)
            points[0, r] = res.getNearestPoint1()
            points[1, r] = res.getNearestPoint2()
            points[2, r] = res.normal
        self._base[near] = dist
        keep = dist < threshold[near]
        if not keep.all():
            near, dist, points = near[keep], dist[keep], points[:, keep]
        if near.size > 1:
            order = np.argsort(dist, kind="stable")
            near, dist, points = near[order], dist[order], points[:, order]
        return Proximity(near, dist, points[0], points[1], points[2])

    def _motion_bounds(self, angles: np.ndarray) -> np.ndarray:
        """Lower bounds of every pair's signed distance at the joint angles ``angles``
        (nv,) [rad] [m], shape (n_pairs,): each pair's last bound or distance less its
        motion bound since (no kinematics; -inf for a pair never bounded)."""
        motion = self._motion
        np.subtract(np.asarray(angles, dtype=float)[:, None], self._anchor, out=motion)
        np.abs(motion, out=motion)
        np.multiply(motion, self._weights, out=motion)
        return self._base - np.add.reduce(motion, axis=0)

    def slack_bounds(self, angles: np.ndarray) -> np.ndarray:
        """Lower bounds of every pair's slack ``distance - required`` at the joint angles
        ``angles`` (nv,) [rad] [m], shape (n_pairs,), from the motion bounds of
        :meth:`query` (no kinematics, no coal, nothing remembered); NaN for a pair that is
        not a planning pair (required ``-inf``) and was never bounded."""
        bounds = self._motion_bounds(np.asarray(angles, dtype=float))
        with np.errstate(invalid="ignore"):  # -inf - -inf: that NaN, without a warning
            return bounds - self.required

    def _query_few(
        self, q: np.ndarray, activation: float, angles: np.ndarray, check: list[int]
    ) -> Proximity:
        """:meth:`query`'s answer from its few candidate ``check`` pairs (indices), one at
        a time in floats: the sphere bound, then coal."""
        required, base, anchor = self.required, self._base, self._anchor
        res = self._result
        self._kinematics(q)
        found = []
        centres: dict[int, list[float]] = {}
        near = self._near
        for k in check:
            threshold = float(required[k]) + activation
            anchor[:, k] = angles
            if k not in near:
                # a pair measured near at its last bound goes to coal at once
                bound = self._sphere_bound(k, centres)
                if bound >= threshold:
                    base[k] = bound
                    continue
            d = self._measure(k)
            base[k] = d
            if d < threshold:
                near.add(k)
                found.append(
                    (d, k, res.getNearestPoint1(), res.getNearestPoint2(), np.array(res.normal))
                )
            else:
                near.discard(k)
        if not found:
            return _EMPTY
        if len(found) == 1:
            d, k, point_a, point_b, normal = found[0]
            return Proximity(
                np.array([k]),
                np.array([d]),
                point_a.reshape(1, 3),
                point_b.reshape(1, 3),
                normal.reshape(1, 3),
            )
        found.sort(key=lambda f: f[0])  # stable: pairs at one distance in index order
        return Proximity(
            np.array([f[1] for f in found]),
            np.array([f[0] for f in found]),
            np.array([f[2] for f in found]).reshape(-1, 3),
            np.array([f[3] for f in found]).reshape(-1, 3),
            np.array([f[4] for f in found]).reshape(-1, 3),
        )

    def _sphere_bound(self, k: int, cache: dict[int, list[float]]) -> float:
        """The sphere lower bound of pair ``k`` at the placed kinematics [m] (``cache``:
        the sphere centres made at these kinematics, by object)."""
        a, b = self._pair_list[k]
        radius = self._radius_list
        ca = cache.get(a)
        if ca is None:
            ca = cache[a] = self._centre_at(a)
        if b == TABLE:
            # signed distance of the centre to the box, less the radius
            x, y, z = self._table_local(ca)
            hx, hy, hz = self._half_list
            ex, ey, ez = abs(x) - hx, abs(y) - hy, abs(z) - hz
            outside = math.sqrt(max(ex, 0.0) ** 2 + max(ey, 0.0) ** 2 + max(ez, 0.0) ** 2)
            return outside + min(max(ex, ey, ez), 0.0) - radius[a]
        cb = cache.get(b)
        if cb is None:
            cb = cache[b] = self._centre_at(b)
        dx, dy, dz = ca[0] - cb[0], ca[1] - cb[1], ca[2] - cb[2]
        return math.sqrt(dx * dx + dy * dy + dz * dz) - radius[a] - radius[b]

    def _centre_at(self, obj: int) -> list[float]:
        """The world sphere centre of object ``obj`` at the placed kinematics [m]."""
        held = self._held_centre.get(obj)
        if held is not None:
            return held
        return self._omi[int(self.joint[obj])].act(self._local_centre[obj]).tolist()

    def _kinematics(self, q: np.ndarray) -> None:
        """Forward kinematics at q (nq,) for :meth:`query`: joint poses only (the sphere
        centres and the coal poses are made on demand)."""
        self.q[:] = q
        self._jacobians_at = None
        self._placed = None
        self._centred = False
        pin.forwardKinematics(self.model, self.data, self.q)

    def _sphere_bounds(self, pairs: np.ndarray) -> np.ndarray:
        """Sphere lower bounds of ``pairs`` (indices) at the kinematics of the last
        :meth:`_kinematics` / :meth:`place` [m], shape like ``pairs``.

        Few pairs (the common case along a path): the centres of their objects only, in
        a loop; many: :meth:`bounds` after every centre (:meth:`place`'s).
        """
        if pairs.size > SMALL_CHECK:
            self._all_centres()
            return self.bounds(pairs)
        omi, joint, local, centres = self._omi, self.joint, self._local_centre, self._centres
        radius, pair_list = self._radius_list, self._pair_list
        out = []
        for k in pairs.tolist():
            a, b = pair_list[k]
            ja = joint[a]
            ca = (omi[int(ja)].act(local[a]) if ja != 0 else centres[a]).tolist()
            if b == TABLE:
                # signed distance of the centre to the box, less the radius
                x, y, z = self._table_local(ca)
                hx, hy, hz = self._half_list
                ex, ey, ez = abs(x) - hx, abs(y) - hy, abs(z) - hz
                outside = math.sqrt(max(ex, 0.0) ** 2 + max(ey, 0.0) ** 2 + max(ez, 0.0) ** 2)
                out.append(outside + min(max(ex, ey, ez), 0.0) - radius[a])
            else:
                jb = joint[b]
                cb = (omi[int(jb)].act(local[b]) if jb != 0 else centres[b]).tolist()
                dx, dy, dz = ca[0] - cb[0], ca[1] - cb[1], ca[2] - cb[2]
                out.append(math.sqrt(dx * dx + dy * dy + dz * dz) - radius[a] - radius[b])
        return np.array(out)

    def _table_local(self, point: list[float]) -> tuple[float, float, float]:
        """A world point (3 floats) in the table box's frame [m]."""
        (r0, r1, r2), (tx, ty, tz) = self._table_rt
        dx, dy, dz = point[0] - tx, point[1] - ty, point[2] - tz
        return (
            r0[0] * dx + r1[0] * dy + r2[0] * dz,
            r0[1] * dx + r1[1] * dy + r2[1] * dz,
            r0[2] * dx + r1[2] * dy + r2[2] * dz,
        )

    def point_jacobian(self, obj: int, point: np.ndarray) -> np.ndarray:
        """Linear Jacobian of the world point ``point`` fixed to object ``obj``, (3, nv).

        At the configuration of the last :meth:`place`; zero for the table and held objects.
        """
        if obj == TABLE or self.joint[obj] == 0:
            return np.zeros((3, self.model.nv))
        if self._jacobians_at is None:
            pin.computeJointJacobians(self.model, self.data, self.q)
            self._jacobians_at = self.q
        joint = int(self.joint[obj])
        jac = pin.getJointJacobian(self.model, self.data, joint, JACOBIAN_FRAME)
        arm = point - self.data.oMi[joint].translation
        return jac[:3] - pin.skew(arm) @ jac[3:]

    def gradients(self, prox: Proximity) -> np.ndarray:
        """Distance gradients ``n . (J_b(p_b) - J_a(p_a))`` of the measured pairs, (P, nv)."""
        # n . (J_v + w x (p - o)) = [n, (p - o) x n] . [J_v; J_w] for a point p fixed to a
        # joint with origin o (LOCAL_WORLD_ALIGNED joint Jacobian).
        out = np.zeros((prox.pair.size, self.model.nv))
        model, data, joint = self.model, self.data, self.joint
        for r, k in enumerate(prox.pair.tolist()):
            a, b = self._pair_list[k]
            n = prox.normal[r].tolist()
            for obj, point, sign in ((b, prox.point_b[r], 1.0), (a, prox.point_a[r], -1.0)):
                if obj == TABLE or joint[obj] == 0:
                    continue
                if self._jacobians_at is None:
                    pin.computeJointJacobians(model, data, self.q)
                    self._jacobians_at = self.q
                j = int(joint[obj])
                x, y, z = (point - self._omi[j].translation).tolist()
                row = [
                    sign * n[0],
                    sign * n[1],
                    sign * n[2],
                    sign * (y * n[2] - z * n[1]),
                    sign * (z * n[0] - x * n[2]),
                    sign * (x * n[1] - y * n[0]),
                ]
                out[r] += np.array(row) @ pin.getJointJacobian(model, data, j, JACOBIAN_FRAME)
        return out

    def clearance(self, q: np.ndarray) -> tuple[float, int]:
        """(smallest slack ``distance - required`` at q [m], its pair index).

        Only pairs whose bound is below their required distance are measured (any other
        has a non-negative slack), so the answer is exact whenever it is negative, and the
        smallest slack among the measured pairs otherwise; (+inf, -1) when none is.
        """
        prox = self.query(q, 0.0)
        if not prox.pair.size:
            return float("inf"), -1
        slack = prox.distance - self.required[prox.pair]
        r = int(np.argmin(slack))
        return float(slack[r]), int(prox.pair[r])

    def clearances(self, configurations: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`clearance` of each configuration (K, nq): (slack (K,) [m], pair (K,))."""
        out = [self.clearance(q) for q in np.atleast_2d(configurations)]
        return np.array([o[0] for o in out]), np.array([o[1] for o in out], dtype=int)

    def angle_clearances(self, angles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`clearances` of unwrapped angles (K, 7) [rad] (a timing collision hook)."""
        to_config = self.robot.to_config
        return self.clearances(np.array([to_config(a) for a in np.atleast_2d(angles)]))

    def describe(self, pair: int) -> tuple[tuple[str, str], float]:
        """(link names, required distance [m]) of pair ``pair``."""
        return self.pair_links(pair), float(self.required[pair])
