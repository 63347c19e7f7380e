"""Tracking: SurfacePath -> JointPath with one warm-started step QP per waypoint.

At waypoint k the arm starts from the angles accepted at k-1 (``theta_prev``); step QPs
(:mod:`.step`) are solved and the result is integrated until every task's exact error
(contact distance, in-plane error, tilt, and for uni-directional tools the yaw) is within
its tolerance, at most ``max_iterations`` times (``stroke_start_iterations`` where a run
begins). Joint limits with margin and the per-step velocity bound are hard boxes.

Collision avoidance (``IKParams.avoid_collisions``): every step QP also holds the
velocity-damper rows of :class:`~.constraints.CollisionAvoidance` (the arm's hulls vs the
table under the surface and vs the robot's other links, :mod:`.collision_scene`), and a
waypoint is accepted only when, besides the tasks, no pair is farther inside its margin
than ``collision_tolerance`` (exact distances). After tracking, every waypoint is
verified again by the exact distances of every pair.

A waypoint that cannot be met raises :class:`~planner.errors.UnreachableWaypoint`, or
:class:`~planner.errors.CollisionUnavoidable` when a pair of the scene is at its margin
there; a partial path is never returned.

The first waypoint is seeded by :mod:`.branches` (:mod:`.seed`'s multi-start, best
branch first; when no start converges, the starts are tried again without the posture
term, which can hold Newton off a goal reachable only at the margin of a limit), or by
:mod:`.seed_nlp` with ``IKParams.seed_method = "nlp"``; the branches clear of every
collision pair go first, and when every branch collides :mod:`.seed_clear` searches clear
ones with the collision rows (``IKParams.seed_clearance``); if a branch cannot track the
whole path, the next-best branch is tried (``max_branches``). When none can, the first
contact waypoint is seeded instead (``max_reseeds``) and the raised waypoints before it
are reached backwards from there. Later strokes continue from the previous solution, so
the branch never flips. A lift waypoint out of reach is tried again lower above the
surface (:mod:`.lifts`).
"""

from __future__ import annotations

import math
from dataclasses import replace
from operator import gt

import numpy as np
import pinocchio as pin

from extraction import Surface
from extraction.plain import plain

from ..errors import CollisionUnavoidable, InvalidConfig, UnreachableWaypoint
from ..joint_path import JointPath
from ..path import SurfacePath
from ..robot import RobotModel
from .branches import branches, reversed_head
from .collision_scene import CollisionScene
from .constraints import (
    Box,
    CollisionAvoidance,
    JointLimits,
    PathTracking,
    Step,
    SurfaceContact,
    ToolTilt,
    VelocityLimits,
    WorkingDirection,
)
from .kinematics import Kinematics
from .lifts import lowered_goals
from .params import IKParams
from .result import IKResult, TaskErrors
from .seed import solve_pose
from .step import StepSolver
from .targets import Targets, make_targets

UNIDIRECTIONAL = "unidirectional"
OMNIDIRECTIONAL = "omnidirectional"
TOOL_CLASSES = (UNIDIRECTIONAL, OMNIDIRECTIONAL)


def _aimed(
    step: Step,
    theta_prev: np.ndarray,
    dt: float,
    goal_position: np.ndarray,
    goal_rotation: np.ndarray,
    contact: bool,
) -> Step:
    """``step``'s pose (angles, FK, Jacobian) aimed at a new goal [m, rotation (3, 3)],
    with the previous waypoint's angles [rad] and the step duration [s]; built directly
    (``NamedTuple._replace`` costs more on the per-waypoint path)."""
    return Step(
        step.theta,
        theta_prev,
        dt,
        step.position,
        step.rotation,
        step.jacobian,
        goal_position,
        goal_rotation,
        contact,
    )


class _Problem:
    """The constraints and the step solver of one (robot, tool, params) triple."""

    def __init__(
        self,
        robot: RobotModel,
        offset: np.ndarray,
        params: IKParams,
        tool_class: str,
        surface: Surface | None = None,
    ):
        self.robot = robot
        self.params = params
        self.surface = surface
        margin = robot.position_margin if params.position_margin is None else params.position_margin
        self.limits = JointLimits(robot.lower, robot.upper, margin)
        self.velocity = VelocityLimits(robot.velocity)
        tasks = [
            SurfaceContact(params.contact_tolerance, params.lift_tolerance, params.band_fraction),
            PathTracking(params.path_tolerance, params.lift_tolerance, params.band_fraction),
            ToolTilt(params.tilt_tolerance, params.lift_tilt_tolerance, params.band_fraction),
        ]
        if tool_class == UNIDIRECTIONAL:
            tasks.append(
                WorkingDirection(
                    params.yaw_tolerance, params.lift_tilt_tolerance, params.band_fraction
                )
            )
        limited = ~robot.continuous
        center = np.where(
            limited, 0.5 * (np.nan_to_num(robot.lower) + np.nan_to_num(robot.upper)), 0.0
        )
        self.kin = Kinematics(robot, offset)
        self.center, self.limited = center, limited
        self.collision: CollisionAvoidance | None = None
        if params.avoid_collisions:
            scene = CollisionScene(
                robot,
                surface,
                params.collision_margin,
                params.collision_tolerance,
                self_margin=params.self_collision_margin,
            )
            self.collision = CollisionAvoidance(
                scene,
                robot.to_config,
                params.collision_activation,
                params.collision_gain,
                params.collision_tolerance,
                params.collision_rows,
                min(params.step_limit, params.collision_step_limit),
            )
        self.inequalities = () if self.collision is None else (self.collision,)
        self.solver = StepSolver(self.kin, tasks, params, center, limited, self.inequalities)
        self.tol = (self.solver.tolerances(False), self.solver.tolerances(True))
        self._tol_lists = tuple(t.tolist() for t in self.tol)
        self.boxes = (self.limits, self.velocity)
        region = np.full(robot.nv, params.step_limit)
        self.trust = Box(-region, region)
        near = np.full(robot.nv, min(params.step_limit, params.collision_step_limit))
        self.collision_trust = Box(-near, near)
        self._record: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        # the configuration RobotModel.to_config integrates the angles from
        self._neutral = pin.neutral(robot.model)

    def without_posture(self) -> StepSolver:
        """The step solver with the same tasks and no posture term (seed fallback)."""
        params = replace(self.params, posture_weight=0.0)
        return StepSolver(
            self.kin, self.solver.tasks, params, self.center, self.limited, self.inequalities
        )

    def collision_error(self, k: int, targets: Targets, step: Step) -> CollisionUnavoidable | None:
        """The collision error at waypoint k when a pair is at or inside its margin there."""
        if self.collision is None:
            return None
        slack, pairs = self.collision.slack(step)
        # The rows hold a pair one tolerance above its requirement: a pair within two
        # tolerances of it is what stopped the step.
        if not slack.size or slack[0] > 2.0 * self.collision.tol:
            return None
        scene = self.collision.scene
        pair = int(pairs[0])
        knob = "collision_margin" if "table" in scene.pair_links(pair) else "self_collision_margin"
        return CollisionUnavoidable(
            f"waypoint {int(targets.index[k])} (stroke {int(targets.stroke[k])})",
            scene.pair_links(pair),
            float(slack[0] + scene.required[pair]),
            float(scene.required[pair]),
            index=int(targets.index[k]),
            detail=(
                f"the tracking's rows hold each pair ik.collision_tolerance "
                f"({self.collision.tol * 1e3:.1f} mm) above its margin, and this pair, within "
                f"twice that of its margin, stopped the step there (move the base or the "
                f"surface, or lower ik.{knob})"
            ),
        )

    def verify(self, targets: Targets, angles: np.ndarray) -> None:
        """Exact distances at every tracked waypoint; raises CollisionUnavoidable.

        The angles of the last :meth:`track` were measured when each waypoint was
        accepted (every pair whose distance is within the activation band of its margin,
        at exactly these angles), unless a bound showed every slack non-negative there:
        their least slack (or that bound) is read from that record. Other angles are
        measured here.
        """
        if self.collision is None:
            return
        scene, tol = self.collision.scene, self.collision.tol
        record = self._record if self._record is not None and self._record[0] is angles else None
        for k in range(angles.shape[0]):
            if record is not None:
                slack, pair = float(record[1][k]), int(record[2][k])
            else:
                slack, pair = scene.clearance(self.robot.to_config(angles[k]))
            if slack < -tol:
                raise CollisionUnavoidable(
                    f"waypoint {int(targets.index[k])} (stroke {int(targets.stroke[k])})",
                    scene.pair_links(pair),
                    slack + float(scene.required[pair]),
                    float(scene.required[pair]),
                    index=int(targets.index[k]),
                    detail="found by the exact check after tracking",
                )

    def unreachable(
        self, k: int, targets: Targets, step: Step, errors: np.ndarray
    ) -> UnreachableWaypoint:
        """The error for waypoint k, naming the binding joint when relaxing limits helps."""
        p = self.params
        tol = self.tol[int(targets.contact[k])]
        worst = int(np.argmax(errors / tol))
        task = self.solver.tasks[worst]
        detail = f"{task.name} error {errors[worst]:.3g} > tolerance {tol[worst]:.3g}"
        n = self.robot.nv
        free = JointLimits(np.full(n, -np.inf), np.full(n, np.inf), 0.0)
        theta, _, ok = solve_pose(
            self.solver,
            free,
            step.theta,
            targets.position[k],
            targets.rotation[k],
            bool(targets.contact[k]),
            p.stroke_start_iterations,
            p.step_limit,
        )
        joint = None
        bound = "limit"
        if ok:
            over = self.limits.violation(theta)
            if np.any(over > 0.0):
                j = int(np.argmax(over))
                joint = self.robot.joint_names[j]
                detail += (
                    f"; reachable only with {joint} {over[j]:.3f} rad past its limit (margin incl.)"
                )
            else:
                ratio = (
                    np.zeros(n)
                    if step.theta_prev is None
                    else np.abs(theta - step.theta_prev) / (self.robot.velocity * step.dt)
                )
                j = int(np.argmax(ratio))
                if ratio[j] > 1.0:
                    joint, bound = self.robot.joint_names[j], "velocity"
                    detail += f"; needs {joint} at {ratio[j]:.2f}x its velocity limit"
                    detail += _slower_tracking(p.reference_speed, float(ratio[j]))
                else:
                    detail += (
                        "; reachable within limits from here, but the tracking did not "
                        "converge in its iteration budget (raise max_iterations or "
                        "lower max_substep)"
                    )
        else:
            detail += "; out of reach even without joint limits"
        return UnreachableWaypoint(
            int(targets.index[k]),
            int(targets.stroke[k]),
            targets.position[k],
            joint=joint,
            residual=float(errors[worst]),
            detail=detail,
            bound=bound,
        )

    def track(
        self, targets: Targets, theta0: np.ndarray, goal: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(angles (N, 7) [rad], errors (N, n_tasks), iterations (N,), goals (N, 3) [m])
        or raise.

        ``goal`` overrides the waypoints' positions (default ``targets.position``); the
        returned goals are those met, with any lift lowered (:mod:`.lifts`).
        """
        p = self.params
        n = len(targets)
        angles = np.empty((n, self.robot.nv))
        errs: list = []  # per waypoint: the errors per task
        iters: list[int] = []
        # The least measured slack [m] and its pair at each accepted waypoint (every pair
        # farther inside its margin than the tolerance is measured; for :meth:`verify`),
        # or a lower bound that is not negative and -1 where none was measured.
        least: list[tuple[float, int]] = []
        c = self.collision
        self._record = None
        goal = np.array(targets.position if goal is None else goal, dtype=float)
        # (contact, run start, substeps, dt [s]) per waypoint, as Python values
        self._lists = list(
            zip(
                targets.contact.tolist(),
                targets.start.tolist(),
                targets.substeps.tolist(),
                targets.dt.tolist(),
                strict=True,
            )
        )
        theta = np.array(theta0, dtype=float)
        q = self.robot.to_config(theta)
        step = self.solver.state(
            theta, q, None, 0.0, goal[0], targets.rotation[0], bool(targets.contact[0])
        )
        prev = None
        for k in range(n):
            state = (theta, q, step, prev)
            try:
                theta, q, step, e, it = self._waypoint(k, targets, goal, *state)
            except (UnreachableWaypoint, CollisionUnavoidable) as exc:
                if targets.contact[k]:
                    raise
                # A lift out of reach: the same waypoint lower above the surface.
                for lowered in lowered_goals(
                    self.surface, goal[k], p.lift_retries, p.min_lift_height
                ):
                    goal[k] = lowered
                    try:
                        theta, q, step, e, it = self._waypoint(k, targets, goal, *state)
                        break
                    except (UnreachableWaypoint, CollisionUnavoidable):
                        continue
                else:
                    raise exc from None
            angles[k] = theta
            errs.append(e)
            iters.append(it)
            prev = theta
            if c is not None:
                least.append(c.recorded(step.theta))
        if c is None:
            slack, pair = np.full(n, np.inf), np.full(n, -1)
        else:
            slack = np.array([v[0] for v in least])
            pair = np.array([v[1] for v in least], dtype=int)
        self._record = (angles, slack, pair)
        return angles, np.array(errs, dtype=float), np.array(iters, dtype=int), goal

    def _waypoint(
        self,
        k: int,
        targets: Targets,
        goal: np.ndarray,
        theta: np.ndarray,
        q: np.ndarray,
        step: Step,
        prev: np.ndarray | None,
    ):
        """Reach waypoint k's goal ``goal[k]`` from waypoint k-1's state (through its
        intermediate goals); (theta, q, step, errors, iterations)."""
        p = self.params
        contact, start, ns, dt = self._lists[k]
        budget = p.stroke_start_iterations if start else p.max_iterations
        dt /= ns
        total = 0
        if ns > 1:
            # Intermediate goals on the line (and the rotation's geodesic) from k-1 to k,
            # held to the lift tolerances; they are not part of the output.
            p0, r0 = goal[k - 1], targets.rotation[k - 1]
            d_pos = goal[k] - p0
            d_rot = pin.log3(r0.T @ targets.rotation[k])
            for j in range(1, ns):
                s = j / ns
                step = _aimed(step, prev, dt, p0 + s * d_pos, r0 @ pin.exp3(s * d_rot), False)
                theta, q, step, _, it = self._reach(
                    k, targets, step, theta, q, False, p.stroke_start_iterations
                )
                total += it
                prev = theta
        step = _aimed(step, prev, dt, goal[k], targets.rotation[k], contact)
        theta, q, step, e, it = self._reach(k, targets, step, theta, q, contact, budget)
        return theta, q, step, e, total + it

    def _reach(
        self,
        k: int,
        targets: Targets,
        step: Step,
        theta: np.ndarray,
        q: np.ndarray,
        contact: bool,
        budget: int,
    ):
        """Step QPs until ``step``'s goal is met; (theta, q, step, errors, iterations)."""
        solver, boxes, c = self.solver, self.boxes, self.collision
        stack = solver.stack
        tol = self._tol_lists[bool(step.contact)]
        e = solver.errors(step) if stack is None else stack.errors(step)
        # the least slack [m] of the pairs measured at theta (+inf without collisions):
        # what the trust region and the acceptance read
        least, ctol = math.inf, math.inf
        if c is not None:
            least, ctol = self._least(theta, q), c.tol
        integrate, model, neutral = pin.integrate, self.robot.model, self._neutral
        trust, near = self.trust, self.collision_trust
        it = 0
        # met: no error above its tolerance (as StepSolver.met), no pair inside its margin
        while -least > ctol or any(map(gt, e, tol)):  # e, tol: one entry per task
            if it == budget:
                raise self.failure(k, targets, step, np.array(e))
            # the trust region: collision_step_limit while a pair is inside its margin
            # and pushed out (the hulls' distance is first-order only over small steps)
            res = solver.solve(step, boxes, extra=trust if least >= 0.0 else near)
            it += 1
            if not res.ok:
                raise self.failure(k, targets, step, np.array(e))
            theta = theta + res.x
            # q from the unwrapped angles (RobotModel.to_config): q and theta never drift
            q = integrate(model, neutral, theta)
            step = solver.state(
                theta, q, step.theta_prev, step.dt, step.goal_position, step.goal_rotation, contact
            )
            e = solver.errors(step) if stack is None else stack.errors(step)
            if c is not None:
                least = self._least(theta, q)
        return theta, q, step, e, it

    def _least(self, theta: np.ndarray, q: np.ndarray) -> float:
        """What :meth:`_reach` reads of the least slack at ``theta`` [m]: the collision
        constraint's lower bound when it is not negative (which decides as the measured
        slack would: accepted, and the ordinary trust region), else the measured slack."""
        c = self.collision
        least = c.floor(theta, q)
        if least >= 0.0:
            return least
        c.proximity(theta, q)
        return c.least(theta)[0]

    def failure(
        self, k: int, targets: Targets, step: Step, errors: np.ndarray
    ) -> CollisionUnavoidable | UnreachableWaypoint:
        """The error of a waypoint the tracking gives up on: the collision when a pair is
        at its margin there, else :meth:`unreachable`."""
        return self.collision_error(k, targets, step) or self.unreachable(k, targets, step, errors)


def solve_ik(
    path: SurfacePath,
    robot: RobotModel,
    offset: np.ndarray,
    params: IKParams | None = None,
    *,
    tool_class: str | None = None,
    surface: Surface | None = None,
) -> IKResult:
    """Joint path of the robot's arm following a surface path with a tool.

    Args:
        path: contact-frame poses in the world with contact flags and stroke ids.
        robot: the robot model (limits, torso, base pose).
        offset: the tool's contact-frame pose in the gripper frame
            [x, y, z, qx, qy, qz, qw], shape (7,) [m] (``planner.tools.Tool.offset``).
        params: tolerances and solver settings (default :class:`IKParams`).
        tool_class: "unidirectional" (contact x follows the path's x) or
            "omnidirectional" (yaw about the normal free); default ``path.tool_class``,
            and uni-directional (the stricter) when neither says.
        surface: the surface the table box of the collision scene lies under; default
            ``path.surface`` (``None``: self-collision pairs only).

    Returns:
        The joint path (one row per waypoint), the achieved errors and statistics.

    Raises:
        UnreachableWaypoint: the first waypoint no branch can meet within limits and
            tolerances (index, stroke, position, binding joint or None, residual).
        CollisionUnavoidable: no branch can keep a pair of the collision scene at its
            margin (``IKParams.collision_margin``) at some waypoint (names the waypoint,
            the two links and their distance).
        InvalidConfig: empty or non-finite path, bad offset or tool class.
    """
    params = IKParams() if params is None else params
    tool_class = tool_class or path.tool_class or UNIDIRECTIONAL
    if tool_class not in TOOL_CLASSES:
        raise InvalidConfig(
            f"tool class must be one of {TOOL_CLASSES}, got {tool_class!r}", field="tool_class"
        )
    off = np.asarray(offset, dtype=float).reshape(-1)
    if off.shape != (7,) or not np.all(np.isfinite(off)):
        raise InvalidConfig(f"offset must be 7 finite numbers, got {plain(offset)}", field="offset")
    targets = make_targets(path, params)
    surface = path.surface if surface is None else surface
    prob = _Problem(robot, off, params, tool_class, surface)
    failures: list[UnreachableWaypoint | CollisionUnavoidable] = []
    try:
        seeds = branches(prob, targets, 0, robot)
    except UnreachableWaypoint as exc:
        failures.append(exc)
        seeds = []
    for rank, seed in enumerate(seeds[: params.max_branches]):
        try:
            return _result(prob, targets, seed.theta, None, rank, len(seeds), seed.margin)
        except (UnreachableWaypoint, CollisionUnavoidable) as exc:
            failures.append(exc)
    # No branch of the first waypoint tracks the whole path. Seed where the path is
    # known to be reachable instead, and reach the waypoints before it backwards from
    # there: first the first contact waypoint (the reach map vouches for contact points,
    # not for the raised waypoints before them; a lift may be lowered on the way), then
    # the waypoint where the tracking got stuck (a branch with headroom there).
    contact = np.flatnonzero(targets.contact)
    tried = {0}
    k = int(contact[0]) if contact.size else 0
    total = len(seeds)
    for _ in range(params.max_reseeds):
        if k in tried:
            latest = max(failures, key=lambda f: -1 if f.index is None else f.index)
            k = -1 if latest.index is None else int(latest.index)
            if k in tried or k < 0:
                break
        tried.add(k)
        try:
            later = branches(prob, targets, k, robot)
        except UnreachableWaypoint as exc:
            failures.append(exc)
            continue
        back = replace(make_targets(reversed_head(path, k), params), index=np.arange(k, -1, -1))
        for rank, seed in enumerate(later[: params.max_branches]):
            try:
                angles, _, _, goal = prob.track(back, seed.theta)
                start = np.array(targets.position, dtype=float)
                start[: k + 1] = goal[::-1]
                return _result(
                    prob,
                    targets,
                    angles[-1],
                    start,
                    total + rank,
                    total + len(later),
                    seed.margin,
                )
            except (UnreachableWaypoint, CollisionUnavoidable) as exc:
                failures.append(exc)
        total += len(later)
    # The failure farthest along the path; at the same waypoint a pair at its margin
    # (CollisionUnavoidable) explains more than a residual.
    raise max(
        failures,
        key=lambda f: (-1 if f.index is None else f.index, isinstance(f, CollisionUnavoidable)),
    )


def _result(
    prob: _Problem,
    targets: Targets,
    theta0: np.ndarray,
    goal: np.ndarray | None,
    rank: int,
    branches: int,
    margin: float,
) -> IKResult:
    """The IK result of tracking every waypoint from ``theta0`` (at waypoint 0), or raise."""
    angles, errs, iters, met = prob.track(targets, theta0, goal)
    prob.verify(targets, angles)
    n = len(targets)
    yaw = errs[:, 3] if errs.shape[1] > 3 else np.full(n, math.nan)
    jp = JointPath(prob.robot.joint_names, angles, np.arange(n), targets.contact, targets.stroke)
    te = TaskErrors(errs[:, 0], errs[:, 2], errs[:, 1], yaw, targets.contact.copy())
    lowered = int(np.count_nonzero(np.any(met != targets.position, axis=1)))
    return IKResult(jp, te, iters, rank, branches, margin, lowered)


def _slower_tracking(reference_speed: float, ratio: float) -> str:
    """The advice of a waypoint the velocity bound refuses: the tracking lets each joint
    move at most its velocity limit times the time the tool takes between waypoints at
    ``reference_speed`` [m/s]; an arm ``ratio`` times too slow for that tracks at a lower
    one (the timing then sets the real speed, within the limits)."""
    wanted = 0.9 * reference_speed / ratio
    digit = 10.0 ** math.floor(math.log10(wanted))
    slower = float(f"{math.floor(wanted / digit) * digit:.1g}")  # rounded down: slow enough
    return (
        f" at the tracking's ik.reference_speed {reference_speed:g} m/s: a slower arm tracks "
        f"with ik.reference_speed={slower:g} or less (plan --set, a jobs file's set:; the "
        "timing sets the real speed)"
    )
