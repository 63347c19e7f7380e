"""``cleanplan check``: independent verification of a plan file.

The check re-derives everything from the plan file and the URDF it names. It shares no
code with the planner's constraint, IK or timing code: it rebuilds the robot with
Pinocchio, replays every sample with forward kinematics, reconstructs the motion between
samples by quintic Hermite interpolation (:mod:`planner.checks.resample`) and rasterizes
its own coverage (:mod:`planner.checks.sweep`).

A malformed plan raises :class:`planner.errors.InvalidConfig`; a plan that is well formed
but fails a check is not an error: the returned report says ``passed=False`` and names
the worst sample of every failing check.

Checks, per trajectory (prefixed ``s<k>.`` for segment k of a multi-segment plan):

==========================  ==============================================================
finite                      every number of the plan is finite
time_increasing             time_from_start strictly increasing
fixed_period                every spacing equals the period
position_limits             URDF position limits (non-continuous joints, and held joints)
plan_limits                 the plan's velocity limits do not exceed the URDF's
velocity_samples            |v| <= min(plan, URDF) velocity limit, at the samples
acceleration_samples        |a| <= plan acceleration limit, at the samples
velocity_resampled          the same, on a dense resampling (default 1 kHz)
acceleration_resampled      the same, on the dense resampling
jerk_resampled              jerk of the reconstruction finite (and within a factor of the limit)
fd_velocity                 reported velocities agree with differences of positions
fd_acceleration             reported accelerations agree with differences of positions
contact_distance            contact samples on the surface plane
contact_tilt                contact-frame z along the surface normal on contact samples
contact_inside              contact points inside the surface rectangle
transfer_above              non-contact samples over the surface not below its plane
table_clearance             no arm link (URDF collision meshes) into the table under the surface
self_clearance              no arm link into the body (base, torso, head, laser; not the left arm)
coverage                    covered fraction of the surface (>= coverage_min when set)
==========================  ==============================================================
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .checks.collision import check_table_clearance
from .checks.contact import check_contact, to_surface
from .checks.finite_difference import check_finite_differences
from .checks.item import CheckItem, judge
from .checks.joint_limits import check_plan_limits, check_positions, check_samples
from .checks.plan_file import PlanData, parse_plan, read_json
from .checks.replay import Replay
from .checks.resample import check_resampled
from .checks.self_collision import check_self_clearance
from .checks.sweep import check_coverage, covered_cells
from .checks.time_grid import check_finite, check_time, finite_samples, header_finite
from .checks.tolerances import CheckTolerances, FiniteDifferenceTolerance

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
    "plan_limits",
    "velocity_samples",
    "acceleration_samples",
    "velocity_resampled",
    "acceleration_resampled",
    "jerk_resampled",
    "fd_velocity",
    "fd_acceleration",
    "contact_distance",
    "contact_tilt",
    "contact_inside",
    "transfer_above",
    "table_clearance",
    "self_clearance",
    "coverage",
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
        """Whether every check passed."""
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
        """A plain aligned text table: check, value, limit, unit, result, detail; a verdict."""
        rows = [("check", "value", "limit", "unit", "result", "detail")]
        for it in self.items:
            limit = "-" if it.limit is None else f"{it.relation} {_number(it.limit)}"
            rows.append(
                (
                    it.name,
                    _number(it.value),
                    limit,
                    it.unit,
                    "pass" if it.passed else "FAIL",
                    it.detail,
                )
            )
        widths = [max(len(r[c]) for r in rows) for c in range(5)]
        lines = [
            "  ".join(f"{cell:<{w}}" for cell, w in zip(r[:5], widths, strict=True)) + "  " + r[5]
            for r in rows
        ]
        lines = [line.rstrip() for line in lines]
        if self.passed:
            lines.append(f"PASSED: all {len(self.items)} checks")
        else:
            lines.append(
                f"FAILED: {len(self.failed)} of {len(self.items)} checks: " + ", ".join(self.failed)
            )
        return "\n".join(lines) + "\n"

    def to_dict(self) -> dict:
        """JSON-able: ``{"passed": bool, "items": [{name, value, limit, unit, relation, passed,
        detail, sample}]}``; non-finite values and limits become ``None``."""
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
                    "detail": it.detail,
                    "sample": it.sample,
                }
                for it in self.items
            ],
        }


def _number(x: float) -> str:
    return "nan" if math.isnan(x) else f"{x:.4g}"


def _json_number(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def check_plan(
    plan: dict | str | Path, tolerances: CheckTolerances = DEFAULT_TOLERANCES
) -> CheckReport:
    """Verify a plan file against its URDF, its own limits and its surface.

    Args:
        plan: the plan as a parsed JSON mapping, or the path of a plan JSON file
            (``cleanplan.joint_trajectory/1`` or ``cleanplan.multi_plan/1``).
        tolerances: every tolerance of the checks.

    Returns:
        The report: one item per check (per segment for a multi-segment plan, plus the
        union coverage of segments that share a surface).

    Raises:
        InvalidConfig: the plan is malformed (not JSON, a missing key, a wrong length, a
            joint or frame the URDF lacks), naming the file and the key.
    """
    data, source, folder = read_json(plan)
    trajectories = parse_plan(data, source, folder)
    single = len(trajectories) == 1
    shared = all(_same_surface(trajectories[0], t) for t in trajectories)
    items: list[CheckItem] = []
    union: np.ndarray | None = None
    for k, trajectory in enumerate(trajectories):
        own_min = tolerances.coverage_min if single or not shared else None
        found, covered = _check_trajectory(trajectory, tolerances, own_min)
        prefix = "" if single else f"s{k}."
        items += [CheckItem(prefix + it.name, *_fields(it)) for it in found]
        if covered is not None and shared:
            union = covered if union is None else union | covered
    if not single and shared:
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
            items.append(check_coverage("coverage", union, tolerances.coverage_min, None))
    return CheckReport(items)


def _fields(item: CheckItem) -> tuple:
    return (item.value, item.limit, item.passed, item.detail, item.unit, item.relation, item.sample)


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


def _check_trajectory(
    plan: PlanData, tol: CheckTolerances, coverage_min: float | None
) -> tuple[list[CheckItem], np.ndarray | None]:
    """All checks of one trajectory, and its coverage raster (``None`` if not evaluated)."""
    replay = Replay(plan)
    ok = finite_samples(plan)
    items = [check_finite(plan), *check_time(plan, tol), check_positions(plan, replay, ok, tol)]
    if not header_finite(plan):
        detail = "not evaluated: non-finite robot, tool, surface or limits (see finite)"
        items += [judge(name, np.nan, None, detail=detail) for name in _HEADER_DEPENDENT]
        return items, None
    info = replay.joint_info()
    items.append(check_plan_limits(plan, info))
    items += check_samples(plan, info, ok, tol)
    items += check_resampled(plan, info, ok, tol)
    items += check_finite_differences(plan, ok, tol)
    origin, rotation = replay.contact_frames(plan.positions)
    items += check_contact(plan, origin, rotation, tol)
    items.append(check_table_clearance(plan, replay, tol.table_depth, tol.table_penetration))
    items.append(check_self_clearance(plan, replay, tol.self_penetration))
    covered = covered_cells(
        to_surface(plan, origin),
        plan.contact,
        plan.surface_size,
        plan.tool_width,
        tol.coverage_resolution,
    )
    items.append(check_coverage("coverage", covered, coverage_min, plan.reported_coverage))
    return items, covered
