"""Agreement of the reach map with the planner's IK and with a multi-start IK.

The acceptance of issue 4: on random surfaces, every point the map calls reachable must
be reached by the planner's IK (:func:`planner.ik.solve_ik` on a one-waypoint path)
within its tolerances, and the map's false "unreachable" verdicts, measured against an
independent multi-start point IK, must be at most 1 %.

Notation: a surface's map has ``N`` points; ``R`` of them reachable, ``U = N - R``
unreachable. A *false unreachable* is an unreachable point at which one of ``seeds``
uniform random starts within the joint limits (each yaw of a uni-directional tool, a
generous iteration budget, no patience cut-off) converges to a solution that the map
itself would accept: the same point tolerances, within the limits less the robot's
``position_margin``, and clear by the same collision test (the planner's scene at its
margins, :mod:`.scene`). A
solution in the limits but in collision does not overturn the verdict; an
``out_of_reach`` or ``joint_limit`` verdict overturned by a collision-free solution
counts. Rates are given over the unreachable verdicts (``F / U``, the stricter) and over
all points (``F / N``).

:func:`~planner.reach.surfaces.random_surfaces` draws the seeded surfaces around the
PR2's right-arm workspace with the base at the origin.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np
from scipy.spatial.transform import Rotation

from extraction import Surface

from ..errors import CollisionUnavoidable, InvalidConfig, UnreachableWaypoint
from ..ik import OMNIDIRECTIONAL, IKParams, solve_ik
from ..path import SurfacePath
from ..robot import RobotModel
from ..tools import Tool
from .bounds import reach_bound
from .grid import REASONS, ReachParams, reach_map
from .scene import SceneChecker
from .solver import PointSolver
from .surfaces import SurfaceSampler, random_surfaces

__all__ = [
    "AgreementReport",
    "SurfaceAgreement",
    "SurfaceSampler",
    "measure_agreement",
    "planner_agrees",
    "planner_failure",
    "random_surfaces",
]

#: Random starts of the reference multi-start IK (the issue: at least 32).
REFERENCE_SEEDS = 32
#: Newton iterations per reference start: about 4x the map's cold budget (40), with no
#: patience cut-off, so a slow start still converges.
REFERENCE_ITERATIONS = 150
#: The reference never abandons a start for lack of progress (only for a stalled step or
#: the iteration budget).
REFERENCE_PATIENCE = 10**6


@dataclass(frozen=True)
class SurfaceAgreement:
    """The measurement on one surface.

    Attributes:
        surface: the surface; shape: the map's (ny, nx).
        points, reachable, unreachable: point counts N, R, U.
        reasons: the map's verdict counts, every name of :data:`REASONS`.
        false_unreachable: unreachable points the reference reaches (F).
        false_by_reason: F split by the map's reason.
        false_points: indices of those points in the map, ascending.
        ik_failed: reachable points the planner's IK misses (raises, or a tolerance fails).
        ik_failed_points: their indices.
        ik_failed_by: ik_failed split by :data:`IK_FAILURES`.
        reference_collided: unreachable points where the reference found a solution in
            the limits but every one of them in collision (the verdict stands).
        proved_far: unreachable points the chain bound proves out of reach (no starts run).
        map_seconds, check_seconds: wall-clock time of the map and of the checks [s].
    """

    surface: Surface
    shape: tuple[int, int]
    points: int
    reachable: int
    unreachable: int
    reasons: dict[str, int]
    false_unreachable: int
    false_by_reason: dict[str, int]
    false_points: tuple[int, ...]
    ik_failed: int
    ik_failed_points: tuple[int, ...]
    ik_failed_by: dict[str, int]
    reference_collided: int
    proved_far: int
    map_seconds: float
    check_seconds: float

    @property
    def fraction(self) -> float:
        """Reachable fraction R / N [-]."""
        return self.reachable / self.points

    @property
    def false_rate_unreachable(self) -> float:
        """F / U [-] (0 when nothing is unreachable)."""
        return self.false_unreachable / self.unreachable if self.unreachable else 0.0

    @property
    def false_rate_points(self) -> float:
        """F / N [-]."""
        return self.false_unreachable / self.points


@dataclass(frozen=True)
class AgreementReport:
    """Per-surface measurements and their totals.

    Attributes:
        surfaces: one :class:`SurfaceAgreement` per surface, in input order.
        tool: the tool's name; resolution: the maps' grid spacing [m].
        seeds, iterations: the reference's starts and iterations per start.
    """

    surfaces: tuple[SurfaceAgreement, ...]
    tool: str
    resolution: float
    seeds: int
    iterations: int

    def _sum(self, name: str) -> int:
        return int(sum(getattr(s, name) for s in self.surfaces))

    @property
    def points(self) -> int:
        """Total N."""
        return self._sum("points")

    @property
    def reachable(self) -> int:
        """Total R."""
        return self._sum("reachable")

    @property
    def unreachable(self) -> int:
        """Total U."""
        return self._sum("unreachable")

    @property
    def false_unreachable(self) -> int:
        """Total F."""
        return self._sum("false_unreachable")

    @property
    def ik_failed(self) -> int:
        """Total reachable points the planner's IK misses."""
        return self._sum("ik_failed")

    @property
    def false_rate_unreachable(self) -> float:
        """Total F / U [-] (0 when nothing is unreachable)."""
        return self.false_unreachable / self.unreachable if self.unreachable else 0.0

    @property
    def false_rate_points(self) -> float:
        """Total F / N [-] (0 without points)."""
        return self.false_unreachable / self.points if self.points else 0.0

    @property
    def seconds(self) -> float:
        """Total wall-clock time of maps and checks [s]."""
        return float(sum(s.map_seconds + s.check_seconds for s in self.surfaces))

    @property
    def proved_far(self) -> int:
        """Total unreachable points proved out of reach by the chain bound."""
        return self._sum("proved_far")

    def ik_failed_by(self) -> dict[str, int]:
        """Total ik_failed split by :data:`IK_FAILURES`."""
        return {f: sum(s.ik_failed_by[f] for s in self.surfaces) for f in IK_FAILURES}

    def false_by_reason(self) -> dict[str, int]:
        """Total F split by the map's reason."""
        return {r: sum(s.false_by_reason[r] for s in self.surfaces) for r in REASONS}


def point_path(position: np.ndarray, rotation: np.ndarray, surface: Surface, tool_class: str):
    """A one-waypoint contact :class:`SurfacePath` at ``position`` (3,) [m] with the contact
    frame's world rotation ``rotation`` (3, 3)."""
    quat = Rotation.from_matrix(np.asarray(rotation)).as_quat()
    return SurfacePath(
        np.asarray(position, dtype=float)[None],
        quat[None],
        np.array([True]),
        np.array([0]),
        surface,
        tool_class,
    )


#: Why the planner's IK fails a point (:func:`planner_failure`): ``collision`` (it raised
#: CollisionUnavoidable: a pair stays inside its margin), ``unreachable`` (it raised
#: UnreachableWaypoint), ``tolerance`` (it returned, a task error above its tolerance).
IK_FAILURES = ("collision", "unreachable", "tolerance")


def planner_failure(
    robot: RobotModel,
    tool: Tool,
    surface: Surface,
    position: np.ndarray,
    yaw: float,
    params: IKParams,
) -> str | None:
    """``None`` when :func:`solve_ik` places the contact frame at ``position`` (3,) [m] on
    ``surface`` within ``params``' contact, in-plane, tilt (and, uni-directional, yaw)
    tolerances, else why not (one of :data:`IK_FAILURES`). ``yaw``: the map's contact x
    axis from the surface x axis [rad] (ignored for omni-directional tools). A point the
    tracking reaches only inside a collision margin (``CollisionUnavoidable``) is one the
    planner fails."""
    rot = np.asarray(surface.rotation)
    omni = tool.tool_class == OMNIDIRECTIONAL
    if not omni:
        c, s = math.cos(yaw), math.sin(yaw)
        rot = rot @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    path = point_path(position, rot, surface, tool.tool_class)
    try:
        res = solve_ik(path, robot, tool.offset, params, tool_class=tool.tool_class)
    except CollisionUnavoidable:
        return "collision"
    except UnreachableWaypoint:
        return "unreachable"
    e = res.errors
    ok = (
        e.contact_distance[0] <= params.contact_tolerance
        and e.in_plane[0] <= params.path_tolerance
        and e.tilt[0] <= params.tilt_tolerance
    )
    if not omni:
        ok = ok and e.yaw[0] <= params.yaw_tolerance
    return None if ok else "tolerance"


def planner_agrees(
    robot: RobotModel,
    tool: Tool,
    surface: Surface,
    position: np.ndarray,
    yaw: float,
    params: IKParams,
) -> bool:
    """True when :func:`planner_failure` finds none."""
    return planner_failure(robot, tool, surface, position, yaw, params) is None


class ReferenceIK:
    """The multi-start point IK the map's unreachable verdicts are measured against.

    Args:
        robot, tool: as the map's; reach: the map's settings (tolerances, margin, yaws,
            table model); seeds: random starts; iterations: per start and yaw;
        rng_seed: seed of the starts (uniform within the limits less the margin,
            continuous joints in [-pi, pi)).
        prove_far: skip the starts at points the chain bound (:mod:`.bounds`) proves out of
            reach (no start can converge there; the verdict stands). Same counts, faster.
    """

    def __init__(
        self,
        robot: RobotModel,
        tool: Tool,
        reach: ReachParams,
        seeds: int = REFERENCE_SEEDS,
        iterations: int = REFERENCE_ITERATIONS,
        rng_seed: int = 0,
        prove_far: bool = True,
    ) -> None:
        if seeds < 1 or iterations < 1:
            raise InvalidConfig("seeds and iterations must be >= 1", field="seeds")
        self.robot, self.tool, self.reach = robot, tool, reach
        params = replace(reach.point, patience=REFERENCE_PATIENCE, rng_seed=rng_seed)
        self.solver = PointSolver(robot, tool.offset, params)
        self.iterations = int(iterations)
        sv = self.solver
        lo = np.where(sv.limited, sv.lo, -math.pi)
        hi = np.where(sv.limited, sv.hi, math.pi)
        rng = np.random.default_rng(rng_seed)
        self.starts = lo + (hi - lo) * rng.random((int(seeds), lo.size))
        self.omni = tool.tool_class == OMNIDIRECTIONAL
        self.yaws = (None,) if self.omni else tuple(reach.yaws)
        self.bound = reach_bound(sv) if prove_far else None

    def proved_far(self, surface: Surface, position: np.ndarray) -> bool:
        """True when no configuration places the contact frame at ``position`` (3,) [m] with
        z along the normal of ``surface`` (the wrist centre is beyond the chain bound)."""
        if self.bound is None:
            return False
        return bool(self.bound.far(position, np.asarray(surface.rotation[:, 2]))[0])

    def solve(
        self, surface: Surface, position: np.ndarray, checker: SceneChecker | None
    ) -> tuple[bool, bool]:
        """(a collision-free solution within the limits exists, one in collision was found)
        at ``position`` (3,) [m] on ``surface`` (the table of ``checker``, when given, must
        lie under ``surface``)."""
        rot = np.asarray(surface.rotation)
        n_hat = rot[:, 2].copy()
        basis = rot[:, :2].T.copy()
        collided = False
        if self.proved_far(surface, position):
            return False, collided
        for yaw in self.yaws:
            axis = None if yaw is None else math.cos(yaw) * basis[0] + math.sin(yaw) * basis[1]
            for start in self.starts:
                sol = self.solver.solve(start, position, n_hat, basis, axis, self.iterations)
                if not sol.converged:
                    continue
                if checker is not None and checker.collides(self.solver.config(sol.theta)):
                    collided = True
                    continue
                return True, collided
        return False, collided


def measure_surface(
    robot: RobotModel,
    tool: Tool,
    surface: Surface,
    reach: ReachParams,
    ik: IKParams,
    reference: ReferenceIK,
) -> SurfaceAgreement:
    """The measurement of the module doc on one surface (map with ``reach``, planner IK
    with ``ik``, the ``reference`` multi-start IK)."""
    m = reach_map(robot, tool, surface, reach)
    t0 = time.perf_counter()
    checker = SceneChecker(robot, surface, reach.ik) if reach.check_collision else None
    failed: list[int] = []
    failed_by = {f: 0 for f in IK_FAILURES}
    for k in np.flatnonzero(m.reachable):
        why = planner_failure(robot, tool, surface, m.world[k], float(m.yaw[k]), ik)
        if why is not None:
            failed.append(int(k))
            failed_by[why] += 1
    false: list[int] = []
    by_reason = {r: 0 for r in REASONS}
    stood_in_collision = 0
    unreachable = np.flatnonzero(~m.reachable)
    proved = sum(reference.proved_far(surface, m.world[k]) for k in unreachable)
    for k in unreachable:
        found, collided = reference.solve(surface, m.world[k], checker)
        if found:
            false.append(int(k))
            by_reason[str(m.reason[k])] += 1
        elif collided:
            stood_in_collision += 1
    n = len(m.points)
    r = int(np.count_nonzero(m.reachable))
    return SurfaceAgreement(
        surface=surface,
        shape=m.shape,
        points=n,
        reachable=r,
        unreachable=n - r,
        reasons={x: int(np.count_nonzero(m.reason == x)) for x in REASONS},
        false_unreachable=len(false),
        false_by_reason=by_reason,
        false_points=tuple(false),
        ik_failed=len(failed),
        ik_failed_points=tuple(failed),
        ik_failed_by=failed_by,
        reference_collided=stood_in_collision,
        proved_far=int(proved),
        map_seconds=float(m.seconds),
        check_seconds=time.perf_counter() - t0,
    )


def measure_agreement(
    robot: RobotModel,
    tool: Tool,
    surfaces: Sequence[Surface],
    reach: ReachParams | None = None,
    ik: IKParams | None = None,
    seeds: int = REFERENCE_SEEDS,
    iterations: int = REFERENCE_ITERATIONS,
    rng_seed: int = 0,
    prove_far: bool = True,
    progress: Callable[[int, SurfaceAgreement], None] | None = None,
) -> AgreementReport:
    """Measure every surface (see the module doc).

    Args:
        robot: the robot model (base pose and torso as the maps should use).
        tool: the tool.
        surfaces: the surfaces (e.g. :func:`random_surfaces`).
        reach: the map settings (``None``: the defaults, collision on, as users get them).
        ik: the planner IK's settings and tolerances (``None``: the map's, ``reach.ik``,
            whose collision margins the map holds).
        seeds: reference starts (>= 32 for the issue); iterations: per start and yaw.
        rng_seed: seed of the reference starts.
        prove_far: skip the starts where the chain bound proves the verdict
            (:class:`ReferenceIK`).
        progress: called with (index, result) after each surface.

    Raises:
        InvalidConfig: bad seeds/iterations, or a resolution larger than a surface.
    """
    reach = ReachParams() if reach is None else reach
    ik = reach.ik if ik is None else ik
    reference = ReferenceIK(robot, tool, reach, seeds, iterations, rng_seed, prove_far)
    out: list[SurfaceAgreement] = []
    for i, surf in enumerate(surfaces):
        res = measure_surface(robot, tool, surf, reach, ik, reference)
        out.append(res)
        if progress is not None:
            progress(i, res)
    return AgreementReport(tuple(out), tool.name, reach.resolution, int(seeds), int(iterations))
