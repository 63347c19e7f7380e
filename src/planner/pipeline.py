"""The whole planning chain: pattern + surface -> surface path -> joint path -> timed plan.

``plan_pattern`` is what ``cleanplan plan`` runs::

    pattern --tiling--> SurfacePath --ik--> JointPath --timing--> JointTrajectory

Stage wall-clock times are measured (``Plan.stage_seconds``) but never written into
the plan file, so the same inputs give the same bytes.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from extraction import CleaningPattern, Surface

from .coverage import CoverageParams, coverage
from .errors import InvalidConfig
from .ik import IKParams, IKResult, solve_ik
from .path import SurfacePath
from .robot import RobotModel, load_robot
from .scoring import working_direction
from .tiling import TilingParams, synthesize
from .timing import Limits, StrokeInput, TimingParams, TransitionInput, time_plan
from .tools import Tool, get_tool
from .trajectory import JointTrajectory, save_plan_csv, save_plan_json

#: Tool used when none is named, by the pattern's class.
DEFAULT_TOOL = {"unidirectional": "sweeper", "omnidirectional": "sponge"}

#: Transfer samples whose contact point is farther than this outside the surface
#: rectangle are not held above the surface plane [m]: the table is the surface.
CLEARANCE_FOOTPRINT_MARGIN = 0.05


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
        timing: timing parameters; its ``dt`` is replaced by ``1 / rate``.
    """

    robot: str | Path | None = None
    tool: str | None = None
    torso: float | None = None
    base_pose: tuple[float, float, float] | None = None
    rate: float = 100.0
    tiling: TilingParams = field(default_factory=TilingParams)
    ik: IKParams = field(default_factory=IKParams)
    timing: TimingParams = field(default_factory=TimingParams)

    def __post_init__(self) -> None:
        if not (np.isfinite(self.rate) and 1.0 <= self.rate <= 10000.0):
            raise InvalidConfig(f"rate must be in [1, 10000] Hz, got {self.rate}", field="rate")


@dataclass(frozen=True)
class Plan:
    """A planned, timed trajectory and everything that went into it.

    Attributes:
        trajectory: the joint trajectory at the fixed period.
        path: the tiled surface path that was tracked.
        surface: the target surface.
        tool: the tool.
        robot: the robot model.
        ik: the IK result (joint path and achieved task errors).
        timing_report: per-stroke optimum / executed / lower-bound durations.
        coverage: covered fraction of the surface by the executed contact samples.
        stage_seconds: wall-clock time per stage [s] (not written to files).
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

    def to_plan_dict(self) -> dict[str, Any]:
        """The plan as the plan-JSON mapping of ``docs/formats.md``."""
        return self.trajectory.to_plan_dict(**self._sections())

    def _sections(self) -> dict[str, Any]:
        robot = {
            "urdf": self.robot.urdf,
            "base_pose": [float(v) for v in self.robot.base_pose],
            "fixed_joints": {k: float(v) for k, v in sorted(self.robot.fixed_joints.items())},
        }
        tool = {
            "name": self.tool.name,
            "frame": self.robot.gripper_frame,
            "offset": [float(v) for v in self.tool.offset],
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
        totals = self.timing_report.get("totals", {})
        return {
            "duration": round(self.trajectory.duration, 3),
            "samples": len(self.trajectory),
            "waypoints": len(self.path),
            "strokes": self.path.n_strokes,
            "coverage": round(self.coverage, 4),
            "contact_time": totals.get("contact_time"),
            "planning_seconds": {k: round(v, 4) for k, v in self.stage_seconds.items()},
        }


def _finite_or_none(v: float) -> float | None:
    return round(float(v), 9) if np.isfinite(v) else None


@functools.lru_cache(maxsize=8)
def _cached_robot(
    path: str | None, torso: float | None, base_pose: tuple[float, float, float] | None
) -> RobotModel:
    return load_robot(path, torso=torso, base_pose=None if base_pose is None else list(base_pose))


def get_robot(
    path: str | Path | None = None,
    *,
    torso: float | None = None,
    base_pose: tuple[float, float, float] | None = None,
) -> RobotModel:
    """The robot model, loaded once per process for each (file, torso, base pose)."""
    return _cached_robot(
        None if path is None else str(path),
        torso,
        None if base_pose is None else tuple(float(v) for v in base_pose),
    )


def warm_up(robot: str | Path | None = None) -> None:
    """Load the robot model into this process's cache (for batch workers)."""
    get_robot(robot)


def choose_tool(pattern: CleaningPattern, name: str | None) -> Tool:
    """The named tool, or the default for the pattern's class; refuses a mismatch.

    Raises:
        InvalidConfig: unknown tool, or a uni-directional tool for an omni-directional
            pattern (such a tool cannot move across its working direction).
    """
    tool = get_tool(name or DEFAULT_TOOL[pattern.tool_class])
    if tool.tool_class == "unidirectional" and pattern.tool_class == "omnidirectional":
        raise InvalidConfig(
            f"tool '{tool.name}' is uni-directional but the pattern is omni-directional "
            "(it moves across the stroke); use an omni-directional tool",
            field="tool",
        )
    return tool


def tiling_footprint(tool: Tool) -> tuple[float, float]:
    """Footprint (width, depth) [m] the tiling may count on when the robot executes the path.

    The IK leaves yaw about the normal free for omni-directional tools, so their
    footprint may turn under the path: only the square inscribed in every turned
    footprint, of side min(width, depth), is sure to be swept. Uni-directional tools
    keep their yaw, so their whole footprint counts.
    """
    if tool.tool_class == "omnidirectional":
        side = min(tool.width, tool.depth)
        return side, side
    return tool.width, tool.depth


def plan_pattern(
    pattern: CleaningPattern,
    surface: Surface,
    options: PlanOptions | None = None,
    progress: Callable[[str], None] | None = None,
) -> Plan:
    """Tile ``pattern`` on ``surface`` and plan it (see :func:`plan_path`)."""
    options = PlanOptions() if options is None else options
    tool = choose_tool(pattern, options.tool)
    t0 = time.perf_counter()
    width, depth = tiling_footprint(tool)
    path = synthesize(pattern, surface, options.tiling, tool_width=width, tool_depth=depth)
    seconds = {"tiling": time.perf_counter() - t0}
    return plan_path(
        path,
        surface,
        tool,
        options,
        progress=progress,
        stage_seconds=seconds,
        tool_class=pattern.tool_class,
    )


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

    Raises:
        UnreachableWaypoint: a waypoint cannot be reached (index, stroke, position, joint).
        TimingInfeasible: a segment cannot be timed within the limits.
        InvalidConfig: a malformed robot file or options.
    """
    options = PlanOptions() if options is None else options
    seconds = dict(stage_seconds or {})
    say = progress or (lambda _msg: None)

    t0 = time.perf_counter()
    robot = get_robot(options.robot, torso=options.torso, base_pose=options.base_pose)
    seconds["robot"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    ik = solve_ik(path, robot, tool.offset, options.ik, tool_class=tool_class or path.tool_class)
    seconds["ik"] = time.perf_counter() - t0
    say(f"ik: {len(path)} waypoints in {seconds['ik']:.3f} s")

    t0 = time.perf_counter()
    strokes, transitions = _timing_inputs(ik, path)
    limits = Limits(robot.joint_names, robot.velocity, robot.acceleration, robot.jerk)
    timing = _with_dt(options.timing, 1.0 / options.rate)
    timed = time_plan(
        strokes,
        transitions,
        robot.rest,
        limits,
        tool.max_speed,
        timing,
        min_height=_clearance(robot, tool, surface),
    )
    seconds["timing"] = time.perf_counter() - t0
    say(f"timing: {len(timed.trajectory)} samples in {seconds['timing']:.3f} s")

    t0 = time.perf_counter()
    cov = executed_coverage(timed.trajectory, robot, tool, surface)
    seconds["coverage"] = time.perf_counter() - t0
    return Plan(timed.trajectory, path, surface, tool, robot, ik, timed.report, cov, seconds)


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
    :data:`CLEARANCE_FOOTPRINT_MARGIN` get +inf (nothing is under them).
    """
    L, W = surface.size
    m = CLEARANCE_FOOTPRINT_MARGIN

    def heights(angles: np.ndarray) -> np.ndarray:
        pts, _ = robot.fk_many(np.atleast_2d(angles), tool.offset)
        local = surface.to_surface(pts)
        inside = (
            (local[:, 0] > -m) & (local[:, 0] < L + m) & (local[:, 1] > -m) & (local[:, 1] < W + m)
        )
        return np.where(inside, local[:, 2], np.inf)

    return heights


def executed_coverage(
    traj: JointTrajectory,
    robot: RobotModel,
    tool: Tool,
    surface: Surface,
    params: CoverageParams | None = None,
) -> float:
    """Covered fraction of ``surface`` by the trajectory's contact samples, replayed by FK."""
    idx = np.flatnonzero(traj.contact)
    if idx.size == 0:
        return 0.0
    from scipy.spatial.transform import Rotation

    pos, rot = robot.fk_many(traj.positions[idx], tool.offset)
    quat = Rotation.from_matrix(rot).as_quat()
    # Consecutive contact samples of different strokes must not be joined by a sweep:
    # break the runs where sample indices jump.
    contact = np.ones(idx.size, dtype=bool)
    breaks = np.flatnonzero(np.diff(idx) > 1) + 1
    pts = surface.to_surface(pos)
    heading = working_direction(quat, surface)
    if breaks.size:
        pts = np.insert(pts, breaks, np.nan, axis=0)
        heading = np.insert(heading, breaks, np.array([1.0, 0.0]), axis=0)
        contact = np.insert(contact, breaks, False)
        pts = np.where(np.isnan(pts), 0.0, pts)
    params = CoverageParams() if params is None else params
    return float(coverage(pts, contact, surface, tool, heading=heading, params=params).fraction)


def write_plan(plan: Plan, json_path: str | Path, *, csv_path: str | Path | None = None) -> None:
    """Write the plan JSON (and CSV) atomically."""
    save_plan_json(plan.trajectory, json_path, **plan._sections())
    if csv_path:
        save_plan_csv(plan.trajectory, csv_path)
