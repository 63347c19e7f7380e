"""``cleanplan check``: independent verification of a plan file.

The check re-derives everything from the plan file, the robot file (``--robot``; by
default the bundled robot the plan's ``robot.name`` names), its URDF and SRDF,
``robots/tools.yaml`` and, when given, the surface file the plan was meant for. Limits,
joints and the collision scene come from the robot file, never from the plan. It shares no
code with the planner's robot, constraint, IK or timing code: it rebuilds the robot with
Pinocchio, replays every sample with forward kinematics, reconstructs the motion between
samples by quintic Hermite interpolation (:mod:`planner.checks.resample`) and rasterizes
its own coverage (:mod:`planner.checks.sweep`).

A malformed plan raises :class:`planner.errors.InvalidConfig`; a plan that is well formed
but fails a check is not an error: the returned report says ``passed=False`` and names
the worst sample of every failing check. Rows marked *info* only report.

Checks, per trajectory (prefixed ``s<k>.`` for segment k of a multi-segment plan):

==========================  ==============================================================
finite                      every number of the plan is finite
time_increasing             time_from_start strictly increasing
fixed_period                every spacing equals the period
duration_reported           report.duration is the last sample's time (within 1 us)
robot_match                 robot name, arm joints (in order), URDF and SRDF bytes, base
                            frame, held joints, soft-limit setting (when the plan gives it)
                            and tool frame are the robot file's (and the base pose
                            ``--base``'s)
tool_match                  tool name, class, width and offset are tools.yaml's, mounted by
                            the robot file's tool_mount
surface_match               the plan's surface is the ``--surface`` file's (info without)
position_limits             URDF position limits (non-continuous joints, and held joints)
soft_limits                 the URDF safety controller's soft limits, at the samples, held
                            joints and joints left at neutral (info when the robot file
                            sets limits.soft_limits: false)
plan_limits                 the plan's declared limits do not exceed the robot file's
rest                        velocities and accelerations zero at the first and last sample
velocity_samples            |v| <= the robot's velocity limit, at the samples
acceleration_samples        |a| <= the robot's acceleration limit, at the samples
velocity_resampled          the same, on a dense resampling (default 1 kHz)
acceleration_resampled      the same, on the dense resampling
jerk_resampled              the interpolant's jerk (info)
jerk_transitions            mean jerk between samples <= the robot's jerk limit off the
                            surface (transitions are always jerk-limited)
jerk_strokes                the same on strokes when report.timings.jerk_limited (else info)
fd_velocity                 reported velocities agree with differences of positions
fd_acceleration             reported accelerations agree with differences of positions
contact_distance            contact samples on the surface plane (fails without contact)
contact_tilt                contact-frame z along the surface normal on contact samples
contact_inside              contact points inside the surface rectangle
transfer_above              non-contact samples over the surface not below its plane
working_direction           a uni-directional tool moves along its x axis (info for others)
table_clearance             no collision object of the robot into the table under the surface
self_clearance              no SRDF-enabled pair of objects (one moving) into each other
coverage                    covered fraction of the surface >= coverage_min (0.97)
coverage_reported           measured coverage short of report.coverage by <= 0.005
==========================  ==============================================================
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from extraction import Surface
from extraction.numbers import finite_reals

from .checks.collision import check_table_clearance
from .checks.contact import check_contact, to_surface
from .checks.direction import check_direction
from .checks.expected import read_surface_file
from .checks.finite_difference import check_finite_differences
from .checks.identity import (
    check_declared_limits,
    check_robot_match,
    check_surface_match,
    check_tool_match,
)
from .checks.item import CheckItem, judge
from .checks.jerk import check_jerk
from .checks.joint_limits import check_positions, check_samples, check_soft_limits
from .checks.plan_file import MULTI_FORMAT, PlanData, parse_plan, read_json
from .checks.replay import Replay
from .checks.resample import check_resampled, densified
from .checks.rest import check_rest
from .checks.robot_file import RobotFile, ToolFile, read_robot_file, tool_file
from .checks.self_collision import check_self_clearance
from .checks.sweep import check_coverage, check_reported_coverage, covered_cells
from .checks.time_grid import (
    check_finite,
    check_reported_duration,
    check_time,
    finite_samples,
    header_finite,
    on_grid,
)
from .checks.tolerances import CheckTolerances, FiniteDifferenceTolerance
from .errors import InvalidConfig
from .threads import on_one_blas_thread

__all__ = [
    "CheckItem",
    "CheckReport",
    "CheckTolerances",
    "FiniteDifferenceTolerance",
    "check_plan",
]

#: The default tolerances (frozen, so one shared instance is safe).
DEFAULT_TOLERANCES = CheckTolerances()

#: Checks that need finite limits, robot, tool and surface numbers.
_HEADER_DEPENDENT = (
    "surface_match",
    "plan_limits",
    "rest",
    "velocity_samples",
    "acceleration_samples",
    "velocity_resampled",
    "acceleration_resampled",
    "jerk_resampled",
    "jerk_transitions",
    "jerk_strokes",
    "fd_velocity",
    "fd_acceleration",
    "contact_distance",
    "contact_tilt",
    "contact_inside",
    "transfer_above",
    "working_direction",
    "table_clearance",
    "self_clearance",
    "coverage",
    "coverage_reported",
)


@dataclass(frozen=True)
class CheckReport:
    """The outcome of :func:`check_plan`.

    Attributes:
        items: one :class:`CheckItem` per check, in the order of the module docstring.
    """

    items: list[CheckItem]

    @property
    def passed(self) -> bool:
        """Whether every check passed (info rows never fail)."""
        return all(item.passed for item in self.items)

    @property
    def failed(self) -> list[str]:
        """Names of the checks that failed."""
        return [item.name for item in self.items if not item.passed]

    def __getitem__(self, name: str) -> CheckItem:
        """The item called ``name``."""
        for item in self.items:
            if item.name == name:
                return item
        raise KeyError(name)

    def table(self) -> str:
        """A plain aligned text table: check, value, limit, unit, result (pass, FAIL or
        info), detail; a verdict."""
        rows = [("check", "value", "limit", "unit", "result", "detail")]
        for it in self.items:
            value, bound = _numbers(it.value, it.limit)
            limit = "-" if it.limit is None else f"{it.relation} {bound}"
            rows.append(
                (
                    it.name,
                    value,
                    limit,
                    it.unit,
                    it.state,
                    it.detail,
                )
            )
        widths = [max(len(r[c]) for r in rows) for c in range(5)]
        lines = [
            "  ".join(f"{cell:<{w}}" for cell, w in zip(r[:5], widths, strict=True)) + "  " + r[5]
            for r in rows
        ]
        lines = [line.rstrip() for line in lines]
        checks = sum(not it.info for it in self.items)
        info = len(self.items) - checks
        also = f" ({info} info rows)" if info else ""
        if self.passed:
            lines.append(f"PASSED: all {checks} checks{also}")
        else:
            lines.append(
                f"FAILED: {len(self.failed)} of {checks} checks{also}: " + ", ".join(self.failed)
            )
        return "\n".join(lines) + "\n"

    def to_dict(self) -> dict:
        """JSON-able: ``{"passed": bool, "items": [{name, value, limit, unit, relation, passed,
        state, detail, sample}]}`` (state ``"pass"``, ``"FAIL"`` or ``"info"``); non-finite
        values and limits become ``None``."""
        return {
            "passed": self.passed,
            "items": [
                {
                    "name": it.name,
                    "value": _json_number(it.value),
                    "limit": None if it.limit is None else _json_number(it.limit),
                    "unit": it.unit,
                    "relation": it.relation,
                    "passed": it.passed,
                    "state": it.state,
                    "detail": it.detail,
                    "sample": it.sample,
                }
                for it in self.items
            ],
        }


def _number(x: float, digits: int = 4) -> str:
    return "nan" if math.isnan(x) else f"{x:.{digits}g}"


def _numbers(value: float, limit: float | None) -> tuple[str, str]:
    """A row's value and limit as text: 4 significant digits, or as many as it takes to
    tell them apart when they differ (a jerk 2e-13 over ``jerk_factor=1`` reads
    ``1.0000000000001998 <= 1``, not ``1 <= 1``)."""
    for digits in (4, 6, 9, 12, 17):
        a = _number(value, digits)
        b = "" if limit is None else _number(limit, digits)
        if limit is None or value == limit or a != b or not math.isfinite(value - limit):
            return a, b
    return a, b


def _json_number(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _require_check_types(plan, tolerances, surface, tool, base):
    """(plan, surface) as :func:`check_plan` reads them, or :class:`InvalidConfig` naming
    the first argument of the wrong type. A planner's ``Plan`` is read as the file it
    writes (``to_plan_dict``), and an ``extraction.Surface`` as its mapping."""
    if hasattr(plan, "to_plan_dict"):  # planner.pipeline.Plan: the mapping its file holds
        plan = json.loads(json.dumps(plan.to_plan_dict()))
    if not isinstance(plan, dict | str | os.PathLike):
        raise InvalidConfig(
            f"expected a plan file path or its parsed mapping, got {type(plan).__name__}",
            field="plan",
        )
    if not isinstance(tolerances, CheckTolerances):
        raise InvalidConfig(
            f"expected CheckTolerances, got {type(tolerances).__name__} "
            "(dataclasses.replace(CheckTolerances(), NAME=VALUE) sets some)",
            field="tolerances",
        )
    if isinstance(surface, Surface):
        surface = surface.to_dict()
    if surface is not None and not isinstance(surface, dict | str | os.PathLike):
        raise InvalidConfig(
            f"expected a surface YAML path or mapping, got {type(surface).__name__}",
            field="surface",
        )
    if tool is not None and not isinstance(tool, str):
        raise InvalidConfig(f"expected a tool name, got {type(tool).__name__}", field="tool")
    if base is not None and finite_reals(base, 3) is None:
        raise InvalidConfig(
            f"expected x, y, yaw [m, m, rad] (three finite numbers), got {base!r}",
            field="base",
        )
    return plan, surface


@on_one_blas_thread
def check_plan(
    plan: dict | str | Path,
    tolerances: CheckTolerances = DEFAULT_TOLERANCES,
    *,
    robot: str | Path | None = None,
    surface: dict | str | Path | None = None,
    tool: str | None = None,
    base: tuple[float, float, float] | None = None,
) -> CheckReport:
    """Verify a plan file against its robot file, tools.yaml and (optionally) a surface.

    Args:
        plan: the plan as a parsed JSON mapping, the path of a plan JSON file
            (``cleanplan.joint_trajectory/1`` or ``cleanplan.multi_plan/1``), or a
            ``planner.pipeline.Plan`` (read as the mapping its file holds).
        tolerances: every tolerance of the checks.
        robot: the robot the plan must be for: a bundled name or a robot YAML path;
            ``None``: the bundled robot the plan's ``robot.name`` names.
        surface: the surface the plan must be for (a surface YAML path, a mapping of
            ``size``, ``origin``, ``yaw``, ``normal``, or an ``extraction.Surface``);
            ``None``: the plan's own.
        tool: the tool the plan must be for (a tools.yaml name); ``None``: ``tool.name``.
        base: the base pose [x, y, yaw] [m, m, rad] the plan must be for (single-trajectory
            plans only: a multi-segment plan's segments have their own); ``None``: any.

    Returns:
        The report: one item per check (per segment for a multi-segment plan, plus the
        union coverage of segments that share a surface).

    Raises:
        InvalidConfig: the plan, robot file or surface file is malformed (not JSON, a
            missing key, a wrong length, joints other than the robot's arm joints, an
            unknown tool, a URDF Pinocchio cannot read), naming the file and the key; or
            ``base`` is given with a plan of several segments.
    """
    plan, surface = _require_check_types(plan, tolerances, surface, tool, base)
    data, source, folder = read_json(plan)
    trajectories = parse_plan(data, source, folder)
    expected = None if surface is None else read_surface_file(surface)
    single = len(trajectories) == 1
    if base is not None and not single:
        raise InvalidConfig(
            f"--base applies to single-trajectory plans; this plan has {len(trajectories)} "
            "segments, each planned from its own base_pose",
            source=source,
        )
    shared = all(_same_surface(trajectories[0], t) for t in trajectories)
    # a multi-segment file's items are per segment, and its report.coverage is judged as
    # the union's, even when it holds one segment (``--bases`` with one pose)
    segmented = data.get("format") == MULTI_FORMAT
    items: list[CheckItem] = []
    union: np.ndarray | None = None
    for k, trajectory in enumerate(trajectories):
        robot_file = read_robot_file(str(robot) if robot is not None else trajectory.robot_name)
        tool_spec = tool_file(
            tool or trajectory.tool_name, trajectory.source, "--tool" if tool else "tool.name"
        )
        own_min = tolerances.coverage_min if not segmented or not shared else None
        found, covered = _check_trajectory(
            trajectory,
            robot_file,
            tool_spec,
            expected,
            tolerances,
            own_min,
            base if single else None,
        )
        prefix = f"s{k}." if segmented else ""
        items += [CheckItem(prefix + it.name, *_fields(it)) for it in found]
        if covered is not None and shared:
            union = covered if union is None else union | covered
    if segmented and shared:
        if union is None:
            items.append(
                judge(
                    "coverage",
                    np.nan,
                    tolerances.coverage_min,
                    unit="fraction",
                    relation=">=",
                    detail="not evaluated: non-finite header numbers",
                )
            )
        else:
            reported = _union_reported(data, source)
            items.append(check_coverage("coverage", union, tolerances.coverage_min, reported))
            items.append(check_reported_coverage(union, reported, tolerances.coverage_shortfall))
    return CheckReport(items)


def _union_reported(data: dict, source: str | None) -> float | None:
    """A multi-segment plan's ``report.coverage`` (the segments' union, as the planner
    claims it), or ``None`` when it reports none.

    Raises:
        InvalidConfig: it is there but not a finite number in [0, 1].
    """
    report = data.get("report")
    value = report.get("coverage") if isinstance(report, dict) else None
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float) or not 0 <= value <= 1:
        raise InvalidConfig(
            f"expected a fraction in [0, 1], got {value!r}", source=source, field="report.coverage"
        )
    return float(value)


def _fields(item: CheckItem) -> tuple:
    return (
        item.value,
        item.limit,
        item.passed,
        item.detail,
        item.unit,
        item.relation,
        item.sample,
        item.info,
    )


def _same_surface(a: PlanData, b: PlanData) -> bool:
    return all(
        np.array_equal(x, y)
        for x, y in (
            (a.surface_size, b.surface_size),
            (a.surface_origin, b.surface_origin),
            (a.surface_normal, b.surface_normal),
            ([a.surface_yaw], [b.surface_yaw]),
        )
    )


def _robot_limits(plan: PlanData, robot: RobotFile, replay: Replay) -> dict[str, np.ndarray]:
    """The robot file's limits in the plan's joint order: velocity (the URDF's, scaled
    and tightened as the YAML says), acceleration and jerk (the YAML's), shape (n,) each."""
    order = [robot.arm_joints.index(name) for name in plan.joint_names]
    velocity = replay.joint_info().velocity * robot.velocity_scale
    if robot.velocity is not None:
        velocity = np.fmin(velocity, robot.velocity[order])
    return {
        "velocity": velocity,
        "acceleration": robot.acceleration[order],
        "jerk": robot.jerk[order],
    }


def _require_arm_joints(plan: PlanData, robot: RobotFile) -> None:
    """The plan's joints must be the robot file's arm joints (in any order: the order is
    ``robot_match``'s), else :class:`InvalidConfig` naming the first missing or extra one."""
    missing = [j for j in robot.arm_joints if j not in plan.joint_names]
    extra = [j for j in plan.joint_names if j not in robot.arm_joints]
    if missing or extra:
        what = (
            f"misses the arm joint '{missing[0]}'"
            if missing
            else f"has '{extra[0]}', not an arm joint"
        )
        raise InvalidConfig(
            f"{what} of robot {robot.name} ({robot.source}: {', '.join(robot.arm_joints)})",
            source=plan.source,
            field="joint_names",
        )


def _on_file_samples(item: CheckItem, dense: PlanData, plan: PlanData) -> CheckItem:
    """``item`` judged on ``dense`` (the plan with its reconstruction between samples) with
    its sample index turned into the file's: the sample itself, or the one that starts the
    interval, the detail then saying which two samples it lies between."""
    if item.sample is None:
        return item
    t = float(dense.time[item.sample])
    i = int(np.searchsorted(plan.time, t, side="right")) - 1
    i = min(max(i, 0), plan.time.size - 1)
    if abs(float(plan.time[i]) - t) <= 1e-9:
        detail = item.detail.replace(f"sample {item.sample} (", f"sample {i} (")
        return replace(item, sample=i, detail=detail)
    where = f"between samples {i} and {i + 1}, t={t:.4f} s, on their reconstruction"
    detail = item.detail.replace(f"sample {item.sample} (t=", "(t=")
    return replace(item, sample=i, detail=f"{detail} [{where}]")


def _check_trajectory(
    plan: PlanData,
    robot: RobotFile,
    tool: ToolFile,
    surface: dict | None,
    tol: CheckTolerances,
    coverage_min: float | None,
    base: tuple[float, float, float] | None = None,
) -> tuple[list[CheckItem], np.ndarray | None]:
    """All checks of one trajectory, and its coverage raster (``None`` if not evaluated)."""
    _require_arm_joints(plan, robot)
    replay = Replay(plan, robot.urdf_path)
    ok = finite_samples(plan)
    items = [
        check_finite(plan),
        *check_time(plan, tol),
        check_reported_duration(plan, tol),
        check_robot_match(plan, robot, base, tol),
        check_tool_match(plan, robot, tool, tol),
        check_positions(plan, replay, ok, tol),
        check_soft_limits(plan, replay, ok, robot.soft_limits),
    ]
    if not header_finite(plan):
        detail = "not evaluated: non-finite robot, tool, surface or limits (see finite)"
        items += [judge(name, np.nan, 0.0, detail=detail) for name in _HEADER_DEPENDENT]
        return items, None
    limits = _robot_limits(plan, robot, replay)
    items.insert(6, check_surface_match(plan, surface, tol))  # after tool_match
    items.append(check_declared_limits(plan, limits, tol))
    plan = replace(
        plan,
        velocity_limit=limits["velocity"],
        acceleration_limit=limits["acceleration"],
        jerk_limit=limits["jerk"],
    )
    info = replay.joint_info()
    items.append(check_rest(plan, tol))
    items += check_samples(plan, info, ok, tol)
    gridded = on_grid(plan, tol)  # the derivative checks read the exact time grid
    items += check_resampled(gridded, info, ok, tol)
    items += check_jerk(gridded, tol)
    items += check_finite_differences(gridded, ok, tol)
    # the geometry also where a controller interpolating sparse samples moves
    dense = densified(gridded, ok, tol.geometry_period)
    origin, rotation = replay.contact_frames(dense.positions)
    geometry = [
        *check_contact(dense, origin, rotation, tol),
        check_direction(dense, tool, origin, rotation, tol),
        check_table_clearance(
            dense, replay, robot.urdf_path, tol.table_depth, tol.table_penetration
        ),
        check_self_clearance(dense, replay, robot.urdf_path, robot.srdf_path, tol.self_penetration),
    ]
    if dense is not gridded:
        geometry = [_on_file_samples(it, dense, gridded) for it in geometry]
        origin, _ = replay.contact_frames(plan.positions)  # coverage: the plan's samples
    items += geometry

    covered = covered_cells(
        to_surface(plan, origin),
        plan.contact,
        plan.surface_size,
        tool.width,
        tol.coverage_resolution,
    )
    items.append(check_coverage("coverage", covered, coverage_min, plan.reported_coverage))
    items.append(check_reported_coverage(covered, plan.reported_coverage, tol.coverage_shortfall))
    return items, covered
