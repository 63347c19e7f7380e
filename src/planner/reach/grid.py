"""The reach map: which points of a surface the tool's contact frame can be placed on.

Notation: the surface is sampled at the centres of an ``nx`` x ``ny`` grid of cells of
about ``resolution`` [m] (``nx = floor(L / resolution)``, likewise ``ny``); point ``k`` is
row ``k // nx`` (surface y), column ``k % nx`` (surface x). At each point the contact
frame's origin is on the point and its z axis along the surface normal; the yaw about the
normal is free for omni-directional tools and one of ``yaws`` (relative to the surface x
axis, the nominal working direction first) for uni-directional tools.

The grid is swept boustrophedon (row 0 left to right, row 1 right to left, ...). Each point
starts from its reachable neighbours' solutions (the previous point of the sweep, then the
point of the previous row), so a map needs 1-3 Newton steps per point and its solutions
vary smoothly. Only when no neighbour start works are cold starts tried: the rest
configuration, then ``cold_starts`` seeded random ones; where those fail too but the pose
is reached with the limits ignored or reached only in collision, ``limit_starts`` more
seeded random ones (another branch may lie within the limits, or clear). Two wrist-centre tests reject points before any IK
(``out_of_reach``): the proof of :mod:`.bounds` (no configuration reaches them, so the IK
would fail there anyway), then the sampled sphere (``reach_samples``, ``reach_margin``).

Reasons of an unreachable point:
    ``collision``: the pose is reached within the limits, but only with a pair of the
        planner's collision scene closer than the margin the planner's IK holds (an arm
        link's hull within ``collision_margin`` of the table top, or within
        ``self_collision_margin`` of another link's), see :mod:`.scene`;
    ``joint_limit``: the pose is reached when the limits are ignored, never within them;
    ``out_of_reach``: no start reaches the pose at all.
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass, field

import numpy as np

from extraction import Surface

from ..errors import InvalidConfig
from ..ik.params import IKParams
from ..robot import RobotModel
from ..threads import on_one_blas_thread
from ..tools import Tool
from .bounds import reach_bound
from .scene import SceneChecker
from .solver import PointParams, PointSolver

REACHABLE = "reachable"
OUT_OF_REACH = "out_of_reach"
JOINT_LIMIT = "joint_limit"
COLLISION = "collision"
REASONS = (REACHABLE, OUT_OF_REACH, JOINT_LIMIT, COLLISION)
#: Default yaws of a uni-directional tool's x axis from the surface x axis [rad]: the
#: nominal working direction first, then across it and backwards.
DEFAULT_YAWS = (0.0, math.pi / 2.0, -math.pi / 2.0, math.pi)


@dataclass(frozen=True)
class ReachParams:
    """Settings of a reach map.

    Attributes:
        resolution: grid spacing [m]. 2 cm: a quarter of the smallest tool footprint.
        yaws: yaws tried for uni-directional tools [rad], nominal first.
        reach_margin: added to the sampled largest wrist-centre distance before the sphere
            test rejects a point [m]. 3 cm: sampling underestimates the true largest.
        reach_samples: random configurations that measure the largest wrist distance.
        point: the point IK.
        ik: the planner IK's settings whose collision model the map holds
            (:mod:`.scene`: its ``collision_margin`` from the table top and
            ``self_collision_margin`` between links, on the convex hulls), so that a
            point the map calls reachable is one :func:`planner.ik.solve_ik` reaches.
        check_collision: check the arm against the table and the body (False skips
            collision entirely).
    """

    resolution: float = 0.02
    yaws: tuple[float, ...] = DEFAULT_YAWS
    reach_margin: float = 0.03
    reach_samples: int = 4000
    point: PointParams = field(default_factory=PointParams)
    ik: IKParams = field(default_factory=IKParams)
    check_collision: bool = True

    def __post_init__(self) -> None:
        r = self.resolution
        if not (isinstance(r, int | float) and math.isfinite(r) and r > 0.0):
            raise InvalidConfig(f"must be a positive length [m], got {r!r}", field="resolution")
        if not self.yaws:
            raise InvalidConfig("at least one yaw is needed", field="yaws")
        if self.reach_margin < 0.0 or self.reach_samples < 1:
            raise InvalidConfig("reach_margin >= 0 and reach_samples >= 1 are required")


@dataclass(frozen=True)
class ReachMap:
    """Per-point reachability of one surface from one base pose and torso height.

    Attributes:
        shape: (ny, nx) of the grid; cell: (dx, dy) cell size [m].
        points: surface-frame points (x, y), shape (N, 2) [m], row-major.
        world: the same points in the world, shape (N, 3) [m].
        reason: one of :data:`REASONS` per point, shape (N,).
        margin: smallest distance of a limited joint to its position limit, shape (N,) [rad]
            (NaN where unreachable).
        manipulability: sqrt(det(J J')) of the contact Jacobian, shape (N,) (NaN where
            unreachable).
        theta: the solution, shape (N, 7) [rad] (NaN where unreachable).
        yaw: the contact x axis's yaw from the surface x axis, shape (N,) [rad].
        base_pose: [x, y, yaw] (m, m, rad); torso: held torso height [m].
        iterations: Newton iterations per point, shape (N,) (0 where rejected before any
            IK); seconds: wall-clock time [s]
            (not written to files).
    """

    shape: tuple[int, int]
    cell: tuple[float, float]
    points: np.ndarray
    world: np.ndarray
    reason: np.ndarray
    margin: np.ndarray
    manipulability: np.ndarray
    theta: np.ndarray
    yaw: np.ndarray
    base_pose: np.ndarray
    torso: float
    iterations: np.ndarray
    seconds: float

    @property
    def reachable(self) -> np.ndarray:
        """Mask of reachable points, shape (N,)."""
        return self.reason == REACHABLE

    @property
    def fraction(self) -> float:
        """Reachable fraction of the surface [-] (every cell has the same area)."""
        return float(np.mean(self.reachable))


#: Most grid points of one reach map [-], checked before anything is allocated. A map
#: solves about 7000 points/s, so 200 000 (a 4 x 2 m table at 2 cm, 9 x 5 m at 3 cm) take
#: about half a minute; a 45 m surface at 2 cm (5 million) or 1e-5 m spacing is refused.
MAX_GRID_POINTS = 200_000


def check_grid_size(surface: Surface, resolution: float) -> None:
    """Refuse a grid of more than :data:`MAX_GRID_POINTS` points (InvalidConfig, exit 2)."""
    L, W = surface.size
    count = math.floor(L / resolution + 1e-9) * math.floor(W / resolution + 1e-9)
    if count > MAX_GRID_POINTS:
        raise InvalidConfig(
            f"a {L:g} x {W:g} m surface at {resolution:g} m is {count:.3g} grid points, "
            f"more than the {MAX_GRID_POINTS} allowed (MAX_GRID_POINTS): a coarser resolution",
            field="resolution",
        )


def surface_grid(
    surface: Surface, resolution: float
) -> tuple[tuple[int, int], tuple[float, float], np.ndarray]:
    """((ny, nx), (dx, dy) [m], cell centres in the surface frame, shape (ny*nx, 2) [m]).

    Raises:
        InvalidConfig: the resolution is larger than a side of the surface.
    """
    L, W = surface.size
    if resolution > min(L, W):
        raise InvalidConfig(
            f"resolution {resolution} m is larger than the surface ({L} x {W} m)",
            field="resolution",
        )
    check_grid_size(surface, resolution)
    nx = max(1, int(math.floor(L / resolution + 1e-9)))
    ny = max(1, int(math.floor(W / resolution + 1e-9)))
    dx, dy = L / nx, W / ny
    xs = (np.arange(nx) + 0.5) * dx
    ys = (np.arange(ny) + 0.5) * dy
    gx, gy = np.meshgrid(xs, ys)
    return (ny, nx), (dx, dy), np.column_stack([gx.ravel(), gy.ravel()])


def sweep_order(shape: tuple[int, int]) -> np.ndarray:
    """Point indices in boustrophedon order, shape (ny*nx,)."""
    ny, nx = shape
    idx = np.arange(ny * nx).reshape(ny, nx)
    idx[1::2] = idx[1::2, ::-1]
    return idx.ravel()


def wrist_reach(
    solver: PointSolver, samples: int, rng_seed: int
) -> tuple[np.ndarray, float] | None:
    """(shoulder point (3,) [m], largest sampled shoulder-to-wrist-centre distance [m]).

    The shoulder point is the first arm joint's origin (fixed in the world); the wrist
    centre is the wrist-flex joint's origin. ``None`` when the arm has no wrist centre.
    """
    import pinocchio as pin

    if solver.wrist_offset() is None:
        return None
    model, data = solver.model, solver.data
    rob = solver.robot
    rng = np.random.default_rng(rng_seed)
    lo = np.where(solver.limited, np.nan_to_num(rob.lower), -math.pi)
    span = np.where(solver.limited, np.nan_to_num(rob.upper - rob.lower), 2.0 * math.pi)
    best = 0.0
    shoulder = None
    wrist = model.njoints - 2
    for theta in lo + span * rng.random((samples, lo.size)):
        pin.forwardKinematics(model, data, pin.integrate(model, solver.neutral, theta))
        if shoulder is None:
            shoulder = data.oMi[1].translation.copy()
        best = max(best, float(np.linalg.norm(data.oMi[wrist].translation - shoulder)))
    return shoulder, best


@functools.lru_cache(maxsize=16)
def _sampled_reach(
    robot: RobotModel, offset: tuple[float, ...], point: PointParams, samples: int
) -> tuple[np.ndarray, float] | None:
    """:func:`wrist_reach` of a fresh solver, once per robot object (immutable), tool
    offset, point settings and sample count: the same seeded samples give the same
    sphere, so maps of one robot (base planning, the torso search) sample it once."""
    solver = PointSolver(robot, np.array(offset, dtype=float), point)
    return wrist_reach(solver, samples, point.rng_seed)


def sampled_reach(
    robot: RobotModel, offset: np.ndarray, point: PointParams, samples: int
) -> tuple[np.ndarray, float] | None:
    """The cached :func:`wrist_reach` sphere of ``robot`` holding a tool at ``offset``
    (7,): (shoulder point (3,) [m], radius [m]) or ``None`` (a copy: never shared)."""
    found = _sampled_reach(robot, tuple(float(v) for v in offset), point, int(samples))
    return None if found is None else (found[0].copy(), found[1])


class _Cold:
    """The cold starts, shape (1 + cold_starts, 7) [rad]: rest, then seeded random; and
    the joint-limit starts, shape (limit_starts, 7) [rad], seeded random after them."""

    def __init__(self, solver: PointSolver) -> None:
        rob, p = solver.robot, solver.params
        rng = np.random.default_rng(p.rng_seed)
        lo = np.where(solver.limited, solver.lo, -math.pi)
        hi = np.where(solver.limited, solver.hi, math.pi)
        rand = lo + (hi - lo) * rng.random((p.cold_starts, lo.size))
        self.starts = np.vstack([np.clip(rob.rest, lo, hi), rand])
        self.limit = lo + (hi - lo) * rng.random((p.limit_starts, lo.size))


class ReachContext:
    """What every map of one robot, tool and settings shares: the point solver, the
    wrist sphere, the cold starts and the collision test (:class:`~.scene.SceneChecker`,
    its table moved to each map's surface). Build once to compute many maps of same-size surfaces fast.

    Args:
        robot: the robot model; tool: the tool; params: the map settings.
        surface: a surface of the size the maps will have (sizes the table box).
    """

    def __init__(
        self, robot: RobotModel, tool: Tool, params: ReachParams, surface: Surface
    ) -> None:
        self.robot, self.tool, self.params = robot, tool, params
        self.solver = PointSolver(robot, tool.offset, params.point)
        self.sphere = sampled_reach(robot, tool.offset, params.point, params.reach_samples)
        self.wrist = self.solver.wrist_offset()
        self.bound = reach_bound(self.solver)
        cold = _Cold(self.solver)
        self.cold, self.limit_starts = cold.starts, cold.limit
        self.size = surface.size
        self.checker = SceneChecker(robot, surface, params.ik) if params.check_collision else None


@on_one_blas_thread
def reach_map(
    robot: RobotModel,
    tool: Tool,
    surface: Surface,
    params: ReachParams = ReachParams(),
    context: ReachContext | None = None,
) -> ReachMap:
    """The reach map of ``surface`` for ``robot`` holding ``tool`` (see the module doc).

    ``context`` (built for the same robot, tool, params and surface size) saves the setup.
    """
    t0 = time.perf_counter()
    shape, cell, pts = surface_grid(surface, params.resolution)
    world = surface.to_world(np.column_stack([pts, np.zeros(len(pts))]))
    ctx = context or ReachContext(robot, tool, params, surface)
    if ctx.robot is not robot or ctx.tool is not tool or ctx.size != surface.size:
        raise InvalidConfig("the reach context was built for another robot, tool or size")
    solver, checker = ctx.solver, ctx.checker
    if checker is not None and context is not None:
        checker.move_table(surface)
    n_hat = np.asarray(surface.rotation[:, 2])
    basis = np.asarray(surface.rotation[:, :2]).T.copy()
    free_yaw = tool.tool_class == "omnidirectional"
    yaws = (float("nan"),) if free_yaw else tuple(params.yaws)
    axes = {y: None if free_yaw else math.cos(y) * basis[0] + math.sin(y) * basis[1] for y in yaws}
    cold = ctx.cold
    N = len(pts)
    reason = [OUT_OF_REACH] * N
    # per point: (theta (7,), yaw, Jacobian (6, 7)) of its solution, None until reached
    solved: list[tuple[np.ndarray, float, np.ndarray] | None] = [None] * N
    iters = np.zeros(N, dtype=int)
    nx = shape[1]
    skip = _rejected(world, n_hat, ctx, params.reach_margin).tolist()
    prev: int | None = None
    for k in sweep_order(shape).tolist():
        if skip[k]:
            prev = k
            continue
        goal = world[k]
        warm: list[tuple[np.ndarray, float]] = []
        for j in (prev, k - nx if k >= nx else None):
            if j is not None and solved[j] is not None:
                warm.append(solved[j][:2])
        found, spent, collided = _try(
            solver, checker, goal, n_hat, basis, warm, cold, yaws, axes, free_yaw
        )
        iters[k] = spent
        if found is not None:
            reason[k] = REACHABLE
            solved[k] = found
        else:
            if collided:
                reason[k] = COLLISION
            else:
                reason[k] = _unconstrained(solver, goal, n_hat, basis, cold, yaws, axes)
            if reason[k] != OUT_OF_REACH and len(ctx.limit_starts):
                found, spent, hit = _try(
                    solver, checker, goal, n_hat, basis, [], ctx.limit_starts, yaws, axes, free_yaw
                )
                iters[k] += spent
                if found is not None:
                    reason[k] = REACHABLE
                    solved[k] = found
                elif hit:
                    reason[k] = COLLISION
        prev = k
    theta_out = np.full((N, robot.nv), np.nan)
    yaw_out = np.full(N, np.nan)
    margin = np.full(N, np.nan)
    manip = np.full(N, np.nan)
    ok = [k for k in range(N) if solved[k] is not None]
    if ok:
        theta_out[ok] = [solved[k][0] for k in ok]
        yaw_out[ok] = [solved[k][1] for k in ok]
        margin[ok] = solver.margins_of(theta_out[ok])
        manip[ok] = solver.manipulabilities(np.array([solved[k][2] for k in ok]))
    return ReachMap(
        shape=shape,
        cell=cell,
        points=pts,
        world=world,
        reason=np.array(reason, dtype=str),
        margin=margin,
        manipulability=manip,
        theta=theta_out,
        yaw=yaw_out,
        base_pose=np.array(robot.base_pose, dtype=float),
        torso=float(robot.torso),
        iterations=iters,
        seconds=time.perf_counter() - t0,
    )


#: Points whose sampled-sphere gap is within this of the threshold [m] are tested again
#: point by point exactly as a lone point is (the batched norm may differ in the last bit).
SPHERE_RECHECK = 1.0e-12


def _rejected(world: np.ndarray, n_hat: np.ndarray, ctx: ReachContext, margin: float) -> np.ndarray:
    """Mask of the points rejected before any IK, shape (N,): proved out of reach
    (:meth:`~planner.reach.bounds.ReachBound.far`) or outside the sampled wrist sphere plus
    ``margin`` [m]."""
    w_off, sphere = ctx.wrist, ctx.sphere
    out = np.zeros(len(world), dtype=bool) if ctx.bound is None else ctx.bound.far(world, n_hat)
    if sphere is None or w_off is None:
        return out
    slack = float(np.linalg.norm(w_off[:2]))
    limit = sphere[1] + margin
    centres = world + n_hat * w_off[2]
    gap = np.linalg.norm(centres - sphere[0], axis=1) - slack - limit
    out |= gap > SPHERE_RECHECK
    for k in np.flatnonzero(~out & (np.abs(gap) <= SPHERE_RECHECK)):
        out[k] = np.linalg.norm(centres[k] - sphere[0]) - slack > limit
    return out


def _plans(warm, cold, yaws, free_yaw, p: PointParams):
    """The starts of :func:`_try`, lazily: (theta0, yaw, iteration budget) per warm start
    (its own yaw first), then per cold start and yaw."""
    for theta, yaw in warm:
        yield theta, (yaws[0] if free_yaw else yaw), p.neighbour_iterations
    for theta in cold:
        for y in yaws:
            yield theta, y, p.cold_iterations


def _try(solver, checker, goal, n_hat, basis, warm, cold, yaws, axes, free_yaw):
    """First collision-free solution: warm starts, then cold ones; (found, iters, collided)."""
    spent = 0
    collided = False
    plans = _plans(warm, cold, yaws, free_yaw, solver.params)
    for theta0, yaw, budget in plans:
        sol = solver.solve(theta0, goal, n_hat, basis, axes[yaw] if not free_yaw else None, budget)
        spent += sol.iterations
        if not sol.converged:
            continue
        if checker is not None and checker.collides(solver.config(sol.theta)):
            collided = True
            continue
        return (sol.theta, yaw, sol.jacobian), spent, collided
    return None, spent, collided


def _unconstrained(solver, goal, n_hat, basis, cold, yaws, axes) -> str:
    """``joint_limit`` when some start reaches the pose with the limits ignored."""
    for theta0 in cold[:2]:
        for y in yaws:
            sol = solver.solve(
                theta0, goal, n_hat, basis, axes[y], solver.params.cold_iterations, clip=False
            )
            if sol.converged:
                return JOINT_LIMIT
    return OUT_OF_REACH
