"""The whole planning chain: pattern + surface -> surface path -> joint path -> timed plan.

``plan_pattern`` is what ``cleanplan plan`` runs::

    pattern --tiling--> SurfacePath --ik--> JointPath --timing--> JointTrajectory

Stage wall-clock times are measured (``Plan.stage_seconds``) but never written into
the plan file, so the same inputs give the same bytes.
"""

from __future__ import annotations

import collections
import math
import os
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from extraction import CleaningPattern, Surface
from extraction.numbers import finite_real, finite_reals
from extraction.plain import plain

from .approach_lifts import MAX_DROPPED_LIFTS, droppable, without_lift
from .checks.resample import position_excess_between, quintic_coefficients
from .checks.tolerances import CheckTolerances
from .contact_refine import densify_contact
from .coverage import CoverageParams, coverage
from .detour import Detour, LegJudge, leg_samples
from .errors import (
    CollisionUnavoidable,
    ContactNotHeld,
    ContactOutside,
    ContactSampleError,
    ContactTilted,
    CoverageShort,
    InvalidConfig,
    PositionLimitExceeded,
    UnreachableWaypoint,
)
from .ik import IKParams, IKResult, solve_ik
from .ik.collision_scene import TABLE, CollisionScene
from .ik.smoothing import SmoothingParams, smooth_ik
from .path import SurfacePath
from .reach.footprint import require_base_clear_of_table
from .robot import RobotModel, load_robot
from .robot.default_contact import require_no_default_contact
from .threads import on_one_blas_thread
from .tiling import TilingParams, synthesize
from .timing import Limits, StrokeInput, TimedPlan, TimingParams, TransitionInput, time_plan
from .tools import DEFAULT_TOOL as DEFAULT_TOOL  # re-exported: planner.pipeline.DEFAULT_TOOL
from .tools import Tool, choose_tool, tiling_footprint
from .trajectory import JointTrajectory, save_plan_csv, save_plan_json
from .transition_scene import TransitionScene
from .validation import require_rate

#: Transfer samples whose contact point is farther than this, or than half the tool's
#: width when that is more, outside the surface rectangle are not held above the surface
#: plane [m]: the table is the surface. Half the width is what the plan check watches
#: (its ``transfer_above`` row: the rectangle grown by half the tool width).
CLEARANCE_FOOTPRINT_MARGIN = 0.05

#: Transitions are timed as rest-to-rest motions along straight joint-space lines, which
#: sag below the Cartesian line between their ends. A leg whose contact point comes
#: closer than this to the surface plane (over the footprint) gets a raised via point
#: [m]: 1 cm, a fifth of the default 5 cm lift height, well above IK lift errors (5 mm).
CLEARANCE_FLOOR = 0.01

#: Near a contact end a leg's required height falls linearly to zero; it may sag this
#: much below that [m]: half the timing's 0.5 mm penetration tolerance
#: (``TimingParams.height_tolerance``).
CLEARANCE_SLACK = 2.5e-4

#: Fewest samples per transition leg at which the joint-space line's clearance is
#: evaluated [-]; 32 samples resolve the sag of a short leg (a smooth bow) to a few
#: percent of its depth. Long legs get more (:data:`CLEARANCE_STEP`).
CLEARANCE_SAMPLES = 32

#: Largest joint travel between two samples of a leg in the raising rounds [rad]: a leg
#: across IK branches (3-4 rad on a UR5) hid a 1 cm dip between 32 samples. 0.03 rad
#: (3 cm of a tool 1 m out) finds such dips at a fraction of the cost of the timing's
#: 1 kHz proof; the detour judge samples three times finer (``planner.detour.DETOUR_STEP``).
CLEARANCE_STEP = 0.03

#: Rounds of "add raised via points, re-solve the IK" before the timing judges the
#: remaining legs [-]; each round cuts a leg's sag about four-fold.
CLEARANCE_ROUNDS = 3

#: The planner refuses (``ContactNotHeld``) a timed plan with a contact sample farther
#: than this from the surface plane [m]: the plan check's own ``contact_distance``
#: (0.5 mm), so the planner hands over nothing the check refuses for it. The IK aims
#: inside it (``ik.contact_tolerance``, 0.4 mm).
CONTACT_GATE = CheckTolerances().contact_distance

#: Contact samples of a timed plan may lie at most this far outside the surface
#: rectangle [m]: the plan check's own ``inside_tolerance`` (0.5 mm), for the same reason.
INSIDE_GATE = CheckTolerances().inside_tolerance

#: Contact samples of a timed plan may tilt at most this far off the surface normal
#: [rad]: the plan check's own ``contact_tilt`` tolerance (1 deg), for the same reason.
#: The IK holds contact waypoints within ``ik.tilt_tolerance`` (1 deg, the same), so it
#: is the spline between them that can turn past it.
TILT_GATE = CheckTolerances().tilt

#: A plan tiled over a whole surface must cover at least this fraction of it [-]: the
#: plan check's own ``coverage_min`` (0.97), measured the check's way (a disc of the
#: tool's width swept along the executed contact samples, :func:`executed_coverage`), so
#: a plan the check would refuse for it ends in ``CoverageShort`` (exit 4) instead.
COVERAGE_GATE = CheckTolerances().coverage_min

#: Rounds of "halve the contact waypoints' spacing around the sample the timed path
#: leaves the surface at (:func:`~planner.contact_refine.densify_contact`), track and
#: time again" before ``ContactNotHeld`` is raised [-]; each round pins the spline to
#: the surface at the new midpoints. 2: a failing plan costs at most two more plans.
CONTACT_ROUNDS = 2

#: The planner refuses (``PositionLimitExceeded``) a timed plan whose joints pass their
#: position limits (``RobotModel.lower``/``upper``: the URDF's, narrowed to the soft
#: limits the robot file holds) by more than this [rad or m], on a sample or on the quintic
#: reconstruction between samples at the check's ``resample_rate``: the plan check's own
#: ``position_limits`` (URDF limits less its ``position_margin``, 0), so the planner hands
#: over nothing the check refuses for it.
POSITION_GATE = CheckTolerances().position_margin

#: Rounds of "widen the IK's position margin by the excess found and
#: :data:`POSITION_MARGIN_STEP`, track and time again" before ``PositionLimitExceeded``
#: [-]: the IK holds every waypoint inside the limits less the margin, and the timing's
#: spline between two waypoints at the margin can overshoot it (a robot file without
#: ``limits.position_margin`` keeps none: an xArm7 sponge plan passed joint2's limit by
#: 0.49 mrad). 2: a failing plan costs at most two more plans.
POSITION_ROUNDS = 2

#: Widening of the IK's position margin per round beyond the excess found [rad or m].
POSITION_MARGIN_STEP = 1e-3


@dataclass(frozen=True)
class PlanOptions:
    """Options of one plan.

    Attributes:
        robot: robot YAML, or ``None`` for the bundled ``robots/pr2.yaml``.
        tool: tool name from ``robots/tools.yaml``; ``None`` picks by the pattern's class.
        torso: held torso height [m]; ``None`` keeps the robot file's.
        base_pose: [x, y, yaw] of the base in the world (m, m, rad); ``None`` keeps the file's.
        rate: sample rate of the trajectory [Hz].
        tiling: synthesis parameters.
        ik: IK tolerances and solver settings.
        timing: timing parameters; its ``dt`` is replaced by ``1 / rate``, so it must be
            the default (0.01 s) or ``1 / rate`` (anything else is an
            :class:`InvalidConfig`: the sample period is set by ``rate``).
        smoothing: settings of the optional smoothing NLP of each stroke's joint path
            (:mod:`planner.ik.smoothing`), or ``None`` (default) to time the tracked path.
    """

    robot: str | Path | None = None
    tool: str | None = None
    torso: float | None = None
    base_pose: tuple[float, float, float] | None = None
    rate: float = 100.0
    tiling: TilingParams = field(default_factory=TilingParams)
    ik: IKParams = field(default_factory=IKParams)
    timing: TimingParams = field(default_factory=TimingParams)
    smoothing: SmoothingParams | None = None

    def __post_init__(self) -> None:
        self._check_types()
        require_rate(self.rate)
        dt = self.timing.dt
        if dt != TimingParams().dt and not math.isclose(dt, 1.0 / self.rate, rel_tol=1e-12):
            raise InvalidConfig(
                f"{dt:g} s is not 1 / rate ({1.0 / self.rate:g} s); the sample period is set "
                f"by rate [Hz] (--rate), e.g. rate={1.0 / dt:g}",
                field="timing.dt",
            )

    def _check_types(self) -> None:
        """:class:`InvalidConfig` naming the first option of the wrong type (a Python
        caller's ``base_pose="0,0,0"`` or ``tiling={}``), before anything uses it."""
        if self.robot is not None and not isinstance(self.robot, str | os.PathLike):
            raise InvalidConfig(
                _type_message("a robot YAML path or None", self.robot), field="robot"
            )
        if self.tool is not None and not isinstance(self.tool, str):
            raise InvalidConfig(_type_message("a tool name or None", self.tool), field="tool")
        if self.torso is not None and finite_real(self.torso) is None:
            raise InvalidConfig(_type_message("a height [m] or None", self.torso), field="torso")
        if self.base_pose is not None:
            pose = finite_reals(self.base_pose, 3)
            if pose is None:
                raise InvalidConfig(
                    _type_message(
                        "x, y, yaw [m, m, rad] (three finite numbers) or None", self.base_pose
                    ),
                    field="base_pose",
                )
            # a tuple of its own: the caller's list or array may change later, the options
            # (frozen, hashable) do not
            object.__setattr__(self, "base_pose", pose)
        for name, kind in (("tiling", TilingParams), ("ik", IKParams), ("timing", TimingParams)):
            if not isinstance(getattr(self, name), kind):
                raise InvalidConfig(
                    _type_message(f"an instance of {kind.__name__}", getattr(self, name)),
                    field=name,
                )
        if self.smoothing is not None and not isinstance(self.smoothing, SmoothingParams):
            raise InvalidConfig(
                _type_message("an instance of SmoothingParams or None", self.smoothing),
                field="smoothing",
            )


def _type_message(expected: str, value: object) -> str:
    return f"must be {expected}, got {type(value).__name__} {plain(value)}"


@dataclass(frozen=True)
class Plan:
    """A planned, timed trajectory and everything that went into it.

    Attributes:
        trajectory: the joint trajectory at the fixed period.
        path: the surface path that was tracked: the tiled path plus any raised via
            points :func:`clearance_waypoints` added (lifts, ``stroke`` -1) and contact
            midpoints :func:`~planner.contact_refine.densify_contact` added, less any
            unreachable approach lifts :mod:`planner.approach_lifts` dropped.
        surface: the target surface.
        tool: the tool.
        robot: the robot model.
        ik: the IK result (joint path and achieved task errors).
        timing_report: per-stroke optimum / executed / lower-bound durations.
        coverage: covered fraction of the surface by the executed contact samples.
        stage_seconds: wall-clock time per stage [s] (not written to files).
        smoothing: the smoothing NLP's per-run report, or ``None`` when it was off.
    """

    trajectory: JointTrajectory
    path: SurfacePath
    surface: Surface
    tool: Tool
    robot: RobotModel
    ik: IKResult
    timing_report: dict[str, Any]
    coverage: float
    stage_seconds: dict[str, float]
    smoothing: list[dict[str, Any]] | None = None

    def to_plan_dict(self) -> dict[str, Any]:
        """The plan as the plan-JSON mapping of ``docs/formats.md``."""
        return self.trajectory.to_plan_dict(**self._sections())

    def _sections(self) -> dict[str, Any]:
        robot = {
            "name": self.robot.name,
            "urdf": self.robot.file_reference("urdf"),
            "srdf": self.robot.file_reference("srdf"),
            "base_frame": self.robot.base_frame,
            "base_pose": [float(v) for v in self.robot.base_pose],
            "fixed_joints": {k: float(v) for k, v in sorted(self.robot.fixed_joints.items())},
            "soft_limits": self.robot.holds_soft_limits,
        }
        tool = {
            "name": self.tool.name,
            "class": self.tool.tool_class,
            "frame": self.robot.flange_frame,
            "offset": [round(float(v), 9) for v in self.robot.flange_offset(self.tool.offset)],
            "width": self.tool.width,
        }
        limits = Limits(
            self.robot.joint_names, self.robot.velocity, self.robot.acceleration, self.robot.jerk
        ).to_dict()
        errors = {k: _finite_or_none(v) for k, v in self.ik.errors.summary().items()}
        report = {
            "coverage": round(self.coverage, 6),
            "timings": self.timing_report,
            "ik": {
                "branch": self.ik.branch,
                "branches": self.ik.branches,
                "seed_margin": round(float(self.ik.seed_margin), 6),
                "errors": errors,
                **({} if self.smoothing is None else {"smoothing": self.smoothing}),
            },
            "path": {
                "waypoints": len(self.path),
                "strokes": self.path.n_strokes,
                "contact_waypoints": int(np.count_nonzero(self.path.contact)),
            },
        }
        return {
            "robot": robot,
            "tool": tool,
            "surface": self.surface.to_dict(),
            "limits": limits,
            "report": report,
        }

    def summary(self) -> dict[str, Any]:
        """Short JSON-able summary for the terminal."""
        return {
            "duration": round(self.trajectory.duration, 3),
            "samples": len(self.trajectory),
            "waypoints": len(self.path),
            "strokes": self.path.n_strokes,
            "coverage": round(self.coverage, 4),
            "contact_time": round(float(self.timing_report["contact_time"]), 3),
            "planning_seconds": {k: round(v, 4) for k, v in self.stage_seconds.items()},
        }


def _finite_or_none(v: float) -> float | None:
    return round(float(v), 9) if np.isfinite(v) else None


#: Robot models kept per process (each a few MB): the last this many (file, torso, base).
ROBOT_CACHE_SIZE = 8

_robots: collections.OrderedDict = collections.OrderedDict()
_robots_lock = threading.Lock()


def _file_stamps(model: RobotModel) -> tuple:
    """(path, mtime [ns], size [bytes]) of the robot YAML, URDF and SRDF a model was read
    from (a bundled robot's resources too): a changed file is read again."""
    out = []
    for name in (model.source, model.urdf_path, model.srdf_path):
        file = Path(str(name))
        try:
            st = file.stat()
            out.append((str(file), st.st_mtime_ns, st.st_size))
        except OSError:  # a resource name, or gone: compared as it is
            out.append((str(file), None, None))
    return tuple(out)


def get_robot(
    path: str | Path | None = None,
    *,
    torso: float | None = None,
    base_pose: tuple[float, float, float] | None = None,
) -> RobotModel:
    """The robot model for (file, torso, base pose), loaded once per process and read
    again when the robot YAML, its URDF or its SRDF changed (a limits sweep that rewrites
    the YAML), or a relative path names another file (after ``os.chdir``)."""
    spec = None if path is None else str(path)
    resolved = spec
    if spec is not None and Path(spec).is_file():
        resolved = str(Path(spec).resolve())
    pose = None if base_pose is None else tuple(float(v) for v in base_pose)
    key = (resolved, torso, pose)
    with _robots_lock:
        hit = _robots.get(key)
        if hit is not None and hit[0] == _file_stamps(hit[1]):
            _robots.move_to_end(key)
            return hit[1]
    model = load_robot(spec, torso=torso, base_pose=None if pose is None else list(pose))
    with _robots_lock:
        _robots[key] = (_file_stamps(model), model)
        _robots.move_to_end(key)
        while len(_robots) > ROBOT_CACHE_SIZE:
            _robots.popitem(last=False)
    return model


def warm_up(robot: str | Path | None = None) -> None:
    """Load the robot model into this process's cache (for batch workers)."""
    get_robot(robot)


def plan_pattern(
    pattern: CleaningPattern,
    surface: Surface,
    options: PlanOptions | None = None,
    progress: Callable[[str], None] | None = None,
) -> Plan:
    """Tile ``pattern`` on ``surface`` and plan it (see :func:`plan_path`).

    Raises:
        CoverageShort: the plan's executed coverage (:func:`executed_coverage`) is under
            :data:`COVERAGE_GATE`, the check's ``coverage_min``.
        InvalidConfig, Infeasible: as :func:`plan_path`; InvalidConfig also for an
            argument of the wrong type (a file name where a loaded pattern or surface
            belongs, a mapping for the options).
    """
    options = PlanOptions() if options is None else options
    for value, kind, name, advice in (
        (pattern, CleaningPattern, "pattern", "extraction.load_pattern(path)"),
        (surface, Surface, "surface", "extraction.load_surface(path)"),
        (options, PlanOptions, "options", "PlanOptions(...)"),
    ):
        if not isinstance(value, kind):
            raise InvalidConfig(
                f"expected a {kind.__name__}, got {type(value).__name__} {value!r:.60} "
                f"(use {advice})",
                field=name,
            )
    tool = choose_tool(pattern, options.tool)
    t0 = time.perf_counter()
    width, depth = tiling_footprint(tool)
    path = synthesize(pattern, surface, options.tiling, tool_width=width, tool_depth=depth)
    seconds = {"tiling": time.perf_counter() - t0}
    plan = plan_path(
        path,
        surface,
        tool,
        options,
        progress=progress,
        stage_seconds=seconds,
        tool_class=pattern.tool_class,
    )
    if plan.coverage < COVERAGE_GATE:
        raise CoverageShort(plan.coverage, COVERAGE_GATE, contact_spacing(plan), tool.width)
    return plan


def contact_spacing(plan: Plan) -> float:
    """Largest in-plane distance between consecutive contact samples of one contact run
    of ``plan``'s trajectory, replayed by FK [m] (0 with fewer than two)."""
    idx, pos, _ = contact_poses(plan.trajectory, plan.robot, plan.tool)
    if idx.size < 2:
        return 0.0
    pts = plan.surface.to_surface(pos)[:, :2]
    same_run = np.diff(idx) == 1
    steps = np.linalg.norm(np.diff(pts, axis=0), axis=1)[same_run]
    return float(steps.max(initial=0.0))


@on_one_blas_thread
def plan_path(
    path: SurfacePath,
    surface: Surface,
    tool: Tool,
    options: PlanOptions | None = None,
    *,
    progress: Callable[[str], None] | None = None,
    stage_seconds: dict[str, float] | None = None,
    tool_class: str | None = None,
) -> Plan:
    """Plan a surface path: IK on the robot, then timing, then executed coverage.

    Transition legs whose straight joint-space line would pass too close to the surface,
    or bring a link closer to the table than its margin in the collision scene
    (:func:`collision_scene`), get raised via points (:func:`clearance_waypoints`) and
    the IK is solved again, at most :data:`CLEARANCE_ROUNDS` times. The legs are judged
    on the angles the timing gets: the joint path turned toward the rest pose by whole
    turns. A leg that still fails (its ends on different IK branches, so that its
    straight line swings the arm through a wall) and so is refused by the timing gets a
    joint-space detour via point (:mod:`planner.detour`), and is timed again. The timing
    proves the clearance and the collision
    distances (:class:`~planner.transition_scene.TransitionScene`: the scene's margins,
    or a table pair's own distance at rest where the rest pose is inside its margin) at
    every sample of every transition.

    Raises:
        InvalidConfig: the base footprint overlaps the table under the surface (the check
            and message of ``cleanplan reach``), before any work.
        UnreachableWaypoint: a waypoint cannot be reached (index, stroke, position, joint).
        CollisionUnavoidable: a waypoint or a transition cannot keep a pair of the
            collision scene at its margin (names the place, the two links, the distance).
        TimingInfeasible: a segment cannot be timed within the limits.
        ContactNotHeld: a contact sample of the timed trajectory is farther than the plan
            check's ``contact_distance`` from the surface plane (:func:`hold_contact`;
            the IK aims at ``ik.contact_tolerance``, inside it, so the spline between
            waypoints has room to bulge). ContactOutside and ContactTilted: a contact
            sample past the surface's edge (:func:`keep_inside`) or tilted off its
            normal (:func:`keep_upright`) by more than the check allows, after the same
            rounds of finer contact waypoints.
        InvalidConfig: a malformed robot file or options.
    """
    options = PlanOptions() if options is None else options
    seconds = dict(stage_seconds or {})
    say = progress or (lambda _msg: None)

    t0 = time.perf_counter()
    robot = get_robot(options.robot, torso=options.torso, base_pose=options.base_pose)
    seconds["robot"] = time.perf_counter() - t0
    # the check of cleanplan reach, with its message (exit 2), before the rest pose's
    require_base_clear_of_table(robot.base_pose, robot.footprint, surface)
    require_no_default_contact(robot)  # links the SRDF leaves in collision at rest

    tool_class = tool_class or path.tool_class
    scene = collision_scene(robot, surface, options.ik)
    hook = None if scene is None else TransitionScene(scene, robot.rest)
    if hook is not None and hook.rest_error() is not None:
        raise hook.rest_error()
    require_tool_above_at_rest(robot, tool, surface, options.timing.height_tolerance)
    run = _Planning(surface, tool, robot, tool_class, hook, seconds, say)
    over: PositionLimitExceeded | None = None
    margin = robot.position_margin
    if options.ik.position_margin is not None:
        margin = options.ik.position_margin
    for attempt in range(POSITION_ROUNDS + 1):
        try:
            path, ik, timed, smoothing, poses = _contact_rounds(path, options, run)
        except UnreachableWaypoint as exc:
            if over is None:
                raise
            # the wider margin leaves a waypoint out of reach: the first excess, and why
            raise PositionLimitExceeded(
                over.joint,
                over.time,
                over.excess,
                over.margin,
                f"a margin of {margin:.4g} rad leaves waypoint {exc.index} out of reach",
            ) from None
        t0 = time.perf_counter()
        excess, joint, at = position_excess(timed.trajectory, robot)
        if not excess > POSITION_GATE:
            break
        over = PositionLimitExceeded(joint, at, excess, margin)
        if attempt == POSITION_ROUNDS:
            raise over
        margin += excess + POSITION_MARGIN_STEP
        say(
            f"position: {joint} {excess:.2e} rad past its limit at t={at:.3f} s; "
            f"IK position margin {margin:.4g} rad"
        )
        options = replace(options, ik=replace(options.ik, position_margin=margin))
    cov = executed_coverage(timed.trajectory, robot, tool, surface, poses=poses)
    seconds["coverage"] = time.perf_counter() - t0
    return Plan(
        timed.trajectory, path, surface, tool, robot, ik, timed.report, cov, seconds, smoothing
    )


@dataclass
class _Planning:
    """What every round of one :func:`plan_path` shares: the problem, the collision hook,
    the stage times [s] it adds to, its progress callback, and the approach lifts dropped
    so far (``dropped``, at most :data:`~planner.approach_lifts.MAX_DROPPED_LIFTS`)."""

    surface: Surface
    tool: Tool
    robot: RobotModel
    tool_class: str | None
    hook: TransitionScene | None
    seconds: dict[str, float]
    say: Callable[[str], None]
    dropped: list[int] = field(default_factory=list)


def _contact_rounds(
    path: SurfacePath, options: PlanOptions, run: _Planning
) -> tuple[SurfacePath, IKResult, TimedPlan, list | None, ContactPoses]:
    """:func:`_track_and_time`, then the contact gates (:func:`hold_contact`,
    :func:`keep_inside`, :func:`keep_upright`), with up to :data:`CONTACT_ROUNDS` rounds
    of finer contact waypoints around the sample that breaks one: (the path tracked, IK
    result, timed plan, smoothing report, the contact poses)."""
    surface, tool, robot, say = run.surface, run.tool, run.robot, run.say
    for attempt in range(CONTACT_ROUNDS + 1):
        path, ik, timed, smoothing = _track_and_time(path, options, run)
        poses = contact_poses(timed.trajectory, robot, tool)
        try:
            hold_contact(timed.trajectory, robot, tool, surface, CONTACT_GATE, poses=poses)
            keep_inside(timed.trajectory, surface, INSIDE_GATE, poses)
            keep_upright(timed.trajectory, surface, TILT_GATE, poses)
            return path, ik, timed, smoothing, poses
        except ContactSampleError as exc:
            if attempt == CONTACT_ROUNDS:
                raise
            finer = densify_contact(path, poses[1][np.searchsorted(poses[0], exc.sample)])
            if len(finer) == len(path):
                raise
            say(
                f"contact: sample {exc.sample} off by {exc.amount}; "
                f"{len(finer) - len(path)} more contact waypoints"
            )
            path = finer
    raise AssertionError("unreachable")  # the last round returns or raises


def position_excess(traj: JointTrajectory, robot: RobotModel) -> tuple[float, str, float]:
    """(largest excess over the position limits [rad or m] (``robot.lower``/``upper``: the
    URDF's, narrowed to the soft limits held), its joint, its time [s])
    of ``traj``'s arm joints, at the samples and on the check's quintic reconstruction
    between them at the check's ``resample_rate``, exact when positive; negative when
    inside (then the closest approach at the samples, or on the intervals that could
    reach a limit; continuous joints are not bounded; -inf when every joint is)."""
    lower, upper = robot.lower, robot.upper
    excess = np.fmax(lower - traj.positions, traj.positions - upper)
    i, j = np.unravel_index(int(np.argmax(excess)), excess.shape)
    best = (float(excess[i, j]), robot.joint_names[j], float(traj.time[i]))
    if len(traj) > 1:
        # Only the intervals whose quintic can reach a limit are resampled: on s in [0, 1],
        # |q(s) - c0| <= |c1| + ... + |c5| (the check's own coefficients), so every
        # interval the check's resampling finds past a limit is among them.
        c, h = quintic_coefficients(traj)
        swing = np.abs(c[:, 1:, :]).sum(axis=1)
        near = np.any((c[:, 0, :] + swing > upper) | (c[:, 0, :] - swing < lower), axis=1)
        if near.any():
            ok = np.zeros(len(traj), dtype=bool)
            index = np.flatnonzero(near)
            ok[index] = ok[index + 1] = True
            rate = CheckTolerances().resample_rate
            between, _, jb, t = position_excess_between(
                traj, ok, lower, upper, rate, coefficients=(c, h)
            )
            if between > best[0]:
                best = (between, robot.joint_names[jb], t)
    return best


def _track_and_time(
    path: SurfacePath, options: PlanOptions, run: _Planning
) -> tuple[SurfacePath, IKResult, TimedPlan, list | None]:
    """IK (with the raised via points of :func:`clearance_waypoints`, less the approach
    lifts :func:`_solve` drops, recorded in ``dropped``), the optional smoothing, and the
    timing of ``path``: (the path tracked, IK result, timed plan, smoothing report or
    ``None``). Stage times are added to ``run.seconds``."""
    surface, tool, robot, tool_class = run.surface, run.tool, run.robot, run.tool_class
    hook, seconds, say, dropped = run.hook, run.seconds, run.say, run.dropped
    t0 = time.perf_counter()
    path, ik = _solve(path, surface, tool, robot, options, tool_class, dropped)
    for _ in range(CLEARANCE_ROUNDS):
        raised = clearance_waypoints(
            ik, path, robot, tool, surface, options.timing.duplicate_tol, hook
        )
        if not raised:
            break
        path, ik = _solve(
            _insert_waypoints(path, raised), surface, tool, robot, options, tool_class, dropped
        )
    seconds["ik"] = seconds.get("ik", 0.0) + time.perf_counter() - t0
    say(f"ik: {len(path)} waypoints in {seconds['ik']:.3f} s")

    smoothing = None
    if options.smoothing is not None:
        t0 = time.perf_counter()
        smoothed = smooth_ik(
            ik, path, robot, tool.offset, options.ik, tool_class, options.smoothing
        )
        ik, smoothing = smoothed.ik, smoothed.report
        seconds["smoothing"] = seconds.get("smoothing", 0.0) + time.perf_counter() - t0
        accepted = sum(r["accepted"] for r in smoothing)
        say(f"smoothing: {accepted} of {len(smoothing)} runs in {seconds['smoothing']:.3f} s")
        ik = _turned(ik, robot)

    t0 = time.perf_counter()
    strokes, transitions = _timing_inputs(ik, path)
    heights = _clearance(robot, tool, surface)
    margin = robot.position_margin
    bounds = (robot.lower + margin, robot.upper - margin)
    judge = LegJudge(heights, hook, CLEARANCE_FLOOR, CLEARANCE_SLACK, *bounds)
    limits = Limits(robot.joint_names, robot.velocity, robot.acceleration, robot.jerk)
    timing = _with_dt(options.timing, 1.0 / options.rate)
    timed = time_plan(
        strokes,
        transitions,
        robot.rest,
        limits,
        tool.max_speed,
        timing,
        min_height=heights,
        collision=hook,
        detour=Detour(judge, robot.rest, options.timing.duplicate_tol),
    )
    seconds["timing"] = seconds.get("timing", 0.0) + time.perf_counter() - t0
    say(f"timing: {len(timed.trajectory)} samples in {seconds['timing']:.3f} s")

    return path, ik, timed, smoothing


def _solve(
    path: SurfacePath,
    surface: Surface,
    tool: Tool,
    robot: RobotModel,
    options: PlanOptions,
    tool_class: str | None,
    dropped: list[int],
) -> tuple[SurfacePath, IKResult]:
    """(the path tracked, its :func:`_turned` IK): ``path`` less the approach or retreat
    lifts the tracking cannot reach (:mod:`planner.approach_lifts`), at most
    :data:`~planner.approach_lifts.MAX_DROPPED_LIFTS` over the plan (``dropped`` holds
    the indices dropped so far)."""
    while True:
        try:
            ik = solve_ik(
                path, robot, tool.offset, options.ik, tool_class=tool_class, surface=surface
            )
            return path, _turned(ik, robot)
        except UnreachableWaypoint as exc:
            if len(dropped) >= MAX_DROPPED_LIFTS or not droppable(path, exc.index):
                raise
            dropped.append(exc.index)
            path = without_lift(path, exc.index)


def _turned(ik: IKResult, robot: RobotModel) -> IKResult:
    """``ik`` with its joint path turned by whole turns toward the rest pose
    (:meth:`~planner.joint_path.JointPath.turned_toward`, within the limits less the
    position margin): the angles the transitions are timed from. The clearance of the
    transition legs is judged on these, not on the IK's own branch of the angles, whose
    straight lines from and to the rest pose are other motions in space."""
    margin = robot.position_margin
    lower, upper = robot.lower + margin, robot.upper - margin
    return replace(ik, path=ik.path.turned_toward(robot.rest, lower, upper))


def require_tool_above_at_rest(
    robot: RobotModel, tool: Tool, surface: Surface, tolerance: float
) -> None:
    """CollisionUnavoidable (exit 4) when the tool's contact point is more than
    ``tolerance`` [m] below the surface at the rest pose, over the surface (grown as
    :func:`_clearance` grows it): every plan starts and ends there, and the first
    transition would be refused at its first sample with the advice to add a via point,
    which a user cannot do."""
    height = float(_clearance(robot, tool, surface)(robot.rest)[0])
    if height < -tolerance:
        raise CollisionUnavoidable(
            "the rest pose",
            ("tool", "table"),
            height,
            0.0,
            detail=(
                f"the tool's contact point is {-1e3 * height:.1f} mm below the surface "
                "there, and every plan starts and ends there (move the base or the surface, "
                "or give the robot file a rest pose with the tool above the surface)"
            ),
        )


def _with_dt(params: TimingParams, dt: float) -> TimingParams:
    import dataclasses

    return params if abs(params.dt - dt) < 1e-15 else dataclasses.replace(params, dt=dt)


def _timing_inputs(
    ik: IKResult, path: SurfacePath
) -> tuple[list[StrokeInput], list[TransitionInput]]:
    """Strokes and the S + 1 transitions (approach, between strokes, return) of a joint path."""
    jp = ik.path
    strokes: list[StrokeInput] = []
    transitions: list[TransitionInput] = []
    pending: list[np.ndarray] = []
    for seg in jp.segments():
        rows = jp.angles[seg.slice]
        if seg.kind == "stroke":
            transitions.append(
                TransitionInput(
                    np.concatenate(pending) if pending else np.zeros((0, jp.angles.shape[1]))
                )
            )
            pending = []
            strokes.append(
                StrokeInput.from_positions(
                    rows, path.position[jp.waypoint_index[seg.slice]], jp.contact[seg.slice]
                )
            )
        else:
            pending.append(rows)
    transitions.append(
        TransitionInput(np.concatenate(pending) if pending else np.zeros((0, jp.angles.shape[1])))
    )
    return strokes, transitions


def _clearance(
    robot: RobotModel, tool: Tool, surface: Surface
) -> Callable[[np.ndarray], np.ndarray]:
    """Height of the contact point above the surface plane, per configuration [m].

    Configurations whose contact point is outside the rectangle grown by
    ``max(CLEARANCE_FOOTPRINT_MARGIN, tool.width / 2)`` (:data:`CLEARANCE_FOOTPRINT_MARGIN`)
    get +inf (nothing is under them).
    """
    L, W = surface.size
    m = max(CLEARANCE_FOOTPRINT_MARGIN, 0.5 * float(tool.width))

    def heights(angles: np.ndarray) -> np.ndarray:
        pts = robot.fk_positions(np.atleast_2d(angles), tool.offset)
        local = surface.to_surface(pts)
        inside = (
            (local[:, 0] > -m) & (local[:, 0] < L + m) & (local[:, 1] > -m) & (local[:, 1] < W + m)
        )
        return np.where(inside, local[:, 2], np.inf)

    return heights


def collision_scene(robot: RobotModel, surface: Surface, params: IKParams) -> CollisionScene | None:
    """The planning scene the IK keeps its margin in, for the transitions (or ``None``
    when ``params.avoid_collisions`` is off)."""
    if not params.avoid_collisions:
        return None
    return CollisionScene(
        robot,
        surface,
        params.collision_margin,
        params.collision_tolerance,
        self_margin=params.self_collision_margin,
    )


def rest_collision(
    robot: RobotModel, surface: Surface, params: IKParams | None = None
) -> CollisionUnavoidable | None:
    """The error :func:`plan_path` raises before any tracking when the robot's rest pose
    (every plan starts and ends there) is inside the table under ``surface``, or ``None``
    (also when ``params.avoid_collisions`` is off). ``params`` defaults to ``IKParams()``.
    A scene with that error is one no plan can be made for: the robot would stand in the
    table (or wall) before it moved."""
    scene = collision_scene(robot, surface, IKParams() if params is None else params)
    return None if scene is None else TransitionScene(scene, robot.rest).rest_error()


def clearance_waypoints(
    ik: IKResult,
    path: SurfacePath,
    robot: RobotModel,
    tool: Tool,
    surface: Surface,
    duplicate_tol: float = TimingParams.duplicate_tol,
    scene: TransitionScene | CollisionScene | None = None,
) -> list[tuple[int, np.ndarray, np.ndarray]]:
    """Raised via points for the transition legs that pass too close to the surface.

    A transition is timed as rest-to-rest legs along straight joint-space lines between
    consecutive configurations of the sequence rest, joint path, rest (pairs inside one
    stroke are splines, not legs). A leg fails when its contact point, sampled at
    :data:`CLEARANCE_SAMPLES` points or more (at most :data:`CLEARANCE_STEP` of joint
    travel apart) over the surface's footprint, comes below
    ``min(CLEARANCE_FLOOR, linear blend of its end heights) - CLEARANCE_SLACK``. Its
    via point is the Cartesian midpoint of its ends (for a leg from or to the rest pose:
    its path end) raised along the normal by the missing height plus
    :data:`CLEARANCE_FLOOR` (the two half legs sag about a quarter as much), with the
    orientation of its path end. Legs shorter than ``duplicate_tol``
    (max-abs, [rad]) are dropped by the timing and skipped here.

    With a collision ``scene``, a leg also fails when a link comes closer to the table
    than its required distance at one of the samples (a link sagging into the table
    while the tool stays above it); it is raised by the deficit plus
    :data:`CLEARANCE_FLOOR` likewise. (Self pairs are left to the tracking's margin and
    the timing's proof: raising does not separate them.)

    Returns:
        (insert before this path index, position (3,) [m], quaternion (4,) (x, y, z, w)),
        sorted by index; empty when every leg clears.
    """
    jp = ik.path
    angles = np.vstack([robot.rest[None, :], jp.angles, robot.rest[None, :]])
    index = np.concatenate([[-1], jp.waypoint_index, [len(path)]])
    stroke = np.concatenate([[-1], jp.stroke, [-1]])
    heights = _clearance(robot, tool, surface)
    out: list[tuple[int, np.ndarray, np.ndarray]] = []
    for k in range(angles.shape[0] - 1):
        if stroke[k] >= 0 and stroke[k] == stroke[k + 1]:
            continue
        a, b = angles[k], angles[k + 1]
        if np.max(np.abs(b - a)) <= duplicate_tol:
            continue
        line = leg_samples(a, b, CLEARANCE_SAMPLES, CLEARANCE_STEP)
        s = np.linspace(0.0, 1.0, line.shape[0])
        h = heights(line)
        ends, _ = robot.fk_many(np.vstack([a, b]), tool.offset)
        z = surface.to_surface(ends)[:, 2]
        required = np.minimum(CLEARANCE_FLOOR, (1.0 - s) * z[0] + s * z[1]) - CLEARANCE_SLACK
        deficit = float(np.max(required - h))
        if scene is not None:
            deficit = max(deficit, _table_deficit(scene, line))
        if not deficit > 0.0:
            continue
        before = int(index[k + 1])
        end = before if k == 0 else int(index[k])
        raise_by = (deficit + CLEARANCE_FLOOR) * np.asarray(surface.normal, dtype=float)
        if k == 0 or k == angles.shape[0] - 2:
            # A leg from or to the rest pose: above its path end (the midpoint towards
            # the rest pose may not be reachable with the tool facing the surface).
            position = ends[1 if k == 0 else 0] + raise_by
        else:
            position = 0.5 * (ends[0] + ends[1]) + raise_by
        out.append((before, position, np.asarray(path.orientation[end], dtype=float)))
    return sorted(out, key=lambda r: r[0])


def _table_deficit(scene: TransitionScene | CollisionScene, angles: np.ndarray) -> float:
    """How far the worst table pair is inside its required distance along ``angles`` [m]."""
    slack, pair = scene.angle_clearances(angles)
    table = (pair >= 0) & (scene.pairs[np.maximum(pair, 0), 1] == TABLE)
    return float(np.max(-slack[table], initial=0.0) - scene.tolerance) if np.any(table) else 0.0


def _insert_waypoints(
    path: SurfacePath, extra: list[tuple[int, np.ndarray, np.ndarray]]
) -> SurfacePath:
    """``path`` with lift waypoints (contact False, stroke -1) inserted before the indices."""
    at = np.array([r[0] for r in extra], dtype=int)
    return SurfacePath(
        position=np.insert(path.position, at, np.array([r[1] for r in extra]), axis=0),
        orientation=np.insert(path.orientation, at, np.array([r[2] for r in extra]), axis=0),
        contact=np.insert(path.contact, at, False),
        stroke=np.insert(path.stroke, at, -1),
        surface=path.surface,
        tool_class=path.tool_class,
    )


#: The contact samples of a trajectory replayed by FK: (sample indices (M,), contact
#: positions (M, 3) [m], world-from-contact rotations (M, 3, 3)).
ContactPoses = tuple[np.ndarray, np.ndarray, np.ndarray]


def contact_poses(traj: JointTrajectory, robot: RobotModel, tool: Tool) -> ContactPoses:
    """The contact frame at every contact sample of ``traj`` (one FK pass)."""
    idx = np.flatnonzero(traj.contact)
    pos, rot = robot.fk_many(traj.positions[idx], tool.offset)
    return idx, pos, rot


def hold_contact(
    traj: JointTrajectory,
    robot: RobotModel,
    tool: Tool,
    surface: Surface,
    tolerance: float,
    *,
    poses: ContactPoses | None = None,
) -> None:
    """Every contact sample of ``traj`` within ``tolerance`` [m] of the surface plane
    (``poses``: :func:`contact_poses` of ``traj``, computed when absent).

    Raises:
        ContactNotHeld: the worst sample is farther (it is named).
    """
    idx, pos, _ = contact_poses(traj, robot, tool) if poses is None else poses
    if idx.size == 0:
        return
    off = np.abs(surface.to_surface(pos)[:, 2])
    worst = int(np.argmax(off))
    if off[worst] > tolerance:
        i = int(idx[worst])
        raise ContactNotHeld(i, float(traj.time[i]), float(off[worst]), tolerance)


def keep_inside(
    traj: JointTrajectory, surface: Surface, tolerance: float, poses: ContactPoses
) -> None:
    """Every contact sample of ``traj`` (``poses``: its :func:`contact_poses`) at most
    ``tolerance`` [m] outside the surface rectangle.

    Raises:
        ContactOutside: the worst sample is farther out (it is named).
    """
    idx, pos, _ = poses
    if idx.size == 0:
        return
    p = surface.to_surface(pos)
    L, W = surface.size
    out = np.max(np.stack([-p[:, 0], p[:, 0] - L, -p[:, 1], p[:, 1] - W]), axis=0)
    worst = int(np.argmax(out))
    if out[worst] > tolerance:
        i = int(idx[worst])
        raise ContactOutside(i, float(traj.time[i]), float(out[worst]), tolerance)


def keep_upright(
    traj: JointTrajectory, surface: Surface, tolerance: float, poses: ContactPoses
) -> None:
    """Every contact sample of ``traj`` (``poses``: its :func:`contact_poses`) with the
    contact frame's z axis at most ``tolerance`` [rad] off the surface's outward normal.

    Raises:
        ContactTilted: the worst sample tilts farther (it is named).
    """
    idx, _, rot = poses
    if idx.size == 0:
        return
    normal = np.asarray(surface.rotation, dtype=float)[:, 2]
    tilt = np.arccos(np.clip(rot[:, :, 2] @ normal, -1.0, 1.0))
    worst = int(np.argmax(tilt))
    if tilt[worst] > tolerance:
        i = int(idx[worst])
        raise ContactTilted(i, float(traj.time[i]), float(tilt[worst]), tolerance)


def executed_coverage(
    traj: JointTrajectory,
    robot: RobotModel,
    tool: Tool,
    surface: Surface,
    params: CoverageParams | None = None,
    *,
    poses: ContactPoses | None = None,
) -> float:
    """Covered fraction of ``surface`` by the trajectory's contact samples, replayed by FK
    (``poses``: :func:`contact_poses` of ``traj``, computed when absent): a disc of the
    tool's width swept along them (``coverage(..., disc=True)``), the definition
    ``cleanplan check`` measures, so that the reported figure is the checked one on a
    partly covered surface too (a segment of a multi-base plan), not only where both
    saturate."""
    pts, contact = contact_runs(
        contact_poses(traj, robot, tool) if poses is None else poses, surface
    )
    if not contact.any():
        return 0.0
    params = CoverageParams() if params is None else params
    return float(coverage(pts, contact, surface, tool, params=params, disc=True).fraction)


def contact_runs(poses: ContactPoses, surface: Surface) -> tuple[np.ndarray, np.ndarray]:
    """The contact samples of :func:`contact_poses` in the surface frame, (K, 3) [m], and
    their contact flags (K,): a non-contact row is inserted where the sample indices
    jump, so that no sweep joins two strokes (empty arrays without contact samples)."""
    idx, pos, _ = poses
    pts = surface.to_surface(pos) if idx.size else np.zeros((0, 3))
    contact = np.ones(idx.size, dtype=bool)
    breaks = np.flatnonzero(np.diff(idx) > 1) + 1
    if breaks.size:
        pts = np.insert(pts, breaks, 0.0, axis=0)
        contact = np.insert(contact, breaks, False)
    return pts, contact


def write_plan(plan: Plan, json_path: str | Path, *, csv_path: str | Path | None = None) -> None:
    """Write the plan JSON (and CSV) atomically."""
    save_plan_json(plan.trajectory, json_path, **plan._sections())
    if csv_path:
        save_plan_csv(plan.trajectory, csv_path)
