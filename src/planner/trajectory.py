"""The executable joint trajectory and its plan files (``plan.json``, ``plan.csv``).

A :class:`JointTrajectory` holds joint states sampled at a fixed period. The plan
JSON is shaped like ROS ``trajectory_msgs/JointTrajectory`` (see docs/formats.md,
"Plan JSON")::

    {"format": "cleanplan.joint_trajectory/1", "joint_names": [...],
     "points": [{"time_from_start", "positions", "velocities", "accelerations", "contact"}],
     "robot": {...}, "tool": {...}, "surface": {...},
     "limits": {"velocity", "acceleration", "jerk"},
     "report": {"duration", "coverage", "timings"}}

Byte stability: floats are rounded to ``FLOAT_DECIMALS`` decimals (negative zero
becomes zero) and written with Python's shortest round-trip repr; top-level keys
and point keys keep the order of the format, every other mapping is written with
sorted keys; one point per line.
"""

from __future__ import annotations

import io
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from extraction.io_atomic import write_text_atomic
from extraction.io_read import unreadable

from .errors import InvalidConfig

PLAN_FORMAT = "cleanplan.joint_trajectory/1"
FLOAT_DECIMALS = 9
"""Decimals kept in plan files: 1e-9 rad (rad/s, s) is far below any controller's
resolution, and rounding makes the files byte-stable."""
TIME_STEP_TOL = 1e-6
"""Relative tolerance on the fixed sample period when reading a plan (JSON keeps 9 decimals)."""
POINT_KEYS = ("time_from_start", "positions", "velocities", "accelerations", "contact")
SECTIONS = {
    "robot": ("urdf", "base_pose", "fixed_joints"),
    "tool": ("name", "frame", "offset", "width"),
    "surface": ("size", "origin", "yaw"),
    "limits": ("velocity", "acceleration", "jerk"),
    "report": ("duration", "coverage", "timings"),
}
"""Required keys of each plan section (docs/formats.md, "Plan JSON")."""


@dataclass(frozen=True)
class JointTrajectory:
    """Joint states at a fixed sample period.

    Attributes:
        joint_names: the joints, shape (n,).
        time: sample times from the start, shape (K,) [s], time[0] = 0, fixed period.
        positions: joint angles (unwrapped), shape (K, n) [rad].
        velocities: shape (K, n) [rad/s].
        accelerations: shape (K, n) [rad/s^2].
        contact: True while the tool is on the surface, shape (K,).
        meta: free-form information (e.g. the sample period, segment boundaries).
    """

    joint_names: tuple[str, ...]
    time: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    accelerations: np.ndarray
    contact: np.ndarray
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        names = tuple(str(j) for j in self.joint_names)
        object.__setattr__(self, "joint_names", names)
        t = np.array(self.time, dtype=float)
        k, n = t.shape[0] if t.ndim == 1 else -1, len(names)
        if t.ndim != 1 or k < 1:
            raise InvalidConfig(f"must have shape (K >= 1,), got {t.shape}", field="time")
        for key in ("positions", "velocities", "accelerations"):
            arr = np.array(getattr(self, key), dtype=float)
            if arr.shape != (k, n):
                raise InvalidConfig(f"must have shape ({k}, {n}), got {arr.shape}", field=key)
            if not np.all(np.isfinite(arr)):
                raise InvalidConfig("contains NaN or Inf", field=key)
            arr.setflags(write=False)
            object.__setattr__(self, key, arr)
        c = np.array(self.contact, dtype=bool)
        if c.shape != (k,):
            raise InvalidConfig(f"must have shape ({k},), got {c.shape}", field="contact")
        if not np.all(np.isfinite(t)) or t[0] != 0.0 or np.any(np.diff(t) <= 0.0):
            raise InvalidConfig("must start at 0 and increase strictly", field="time")
        for arr in (t, c):
            arr.setflags(write=False)
        object.__setattr__(self, "time", t)
        object.__setattr__(self, "contact", c)

    def __len__(self) -> int:
        return int(self.time.shape[0])

    @property
    def duration(self) -> float:
        """Time of the last sample [s]."""
        return float(self.time[-1])

    @property
    def period(self) -> float:
        """Sample period [s] (0.0 for a single sample)."""
        return float(self.time[1] - self.time[0]) if len(self) > 1 else 0.0

    def to_plan_dict(
        self, robot: dict, tool: dict, surface: dict, limits: dict, report: dict
    ) -> dict[str, Any]:
        """The plan JSON as a dict (docs/formats.md, "Plan JSON"), floats rounded.

        ``report["duration"]`` is set from the trajectory; ``report`` must hold
        ``coverage`` and ``timings``. Each section's required keys are checked
        (:class:`InvalidConfig` naming the key), and limits must have one value per joint.
        """
        report = {**report, "duration": self.duration}
        sections = {
            "robot": robot,
            "tool": tool,
            "surface": surface,
            "limits": limits,
            "report": report,
        }
        for name, keys in SECTIONS.items():
            sec = sections[name]
            if not isinstance(sec, dict):
                raise InvalidConfig(f"must be a mapping, got {type(sec).__name__}", field=name)
            for key in keys:
                if key not in sec:
                    raise InvalidConfig("missing", field=f"{name}.{key}")
        for key in SECTIONS["limits"]:
            if len(limits[key]) != len(self.joint_names):
                raise InvalidConfig(
                    f"has {len(limits[key])} values for {len(self.joint_names)} joints",
                    field=f"limits.{key}",
                )
        points = [
            {
                "time_from_start": t,
                "positions": p,
                "velocities": v,
                "accelerations": a,
                "contact": bool(c),
            }
            for t, p, v, a, c in zip(
                self.time,
                self.positions,
                self.velocities,
                self.accelerations,
                self.contact,
                strict=True,
            )
        ]
        plan = {"format": PLAN_FORMAT, "joint_names": list(self.joint_names), "points": points}
        plan.update(sections)
        return _normalize(plan)


def _normalize(obj: Any) -> Any:
    """JSON-ready copy: numpy to Python, floats rounded to FLOAT_DECIMALS, -0.0 to 0.0."""
    if isinstance(obj, dict):
        return {str(k): _normalize(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple, np.ndarray)):
        return [_normalize(v) for v in obj]
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        x = float(obj)
        if not math.isfinite(x):
            raise InvalidConfig(f"non-finite number {x} cannot be written to a plan")
        return round(x, FLOAT_DECIMALS) + 0.0
    if obj is None or isinstance(obj, str):
        return obj
    raise InvalidConfig(f"cannot write a {type(obj).__name__} to a plan")


def _dump(obj: Any) -> str:
    return json.dumps(obj, sort_keys=True, separators=(", ", ": "), allow_nan=False)


def plan_to_json(plan: dict[str, Any]) -> str:
    """Byte-stable JSON text of a normalized plan dict (one point per line)."""
    lines = ["{"]
    keys = list(plan)
    for i, key in enumerate(keys):
        end = "," if i < len(keys) - 1 else ""
        if key == "points":
            pts = [
                "{" + ", ".join(f"{json.dumps(k)}: {_dump(p[k])}" for k in POINT_KEYS) + "}"
                for p in plan["points"]
            ]
            lines.append(' "points": [')
            lines.extend(f"  {p}," for p in pts[:-1])
            if pts:
                lines.append(f"  {pts[-1]}")
            lines.append(f" ]{end}")
        else:
            lines.append(f" {json.dumps(key)}: {_dump(plan[key])}{end}")
    lines.append("}")
    return "\n".join(lines) + "\n"


def save_plan_json(
    traj: JointTrajectory,
    path: str | Path,
    *,
    robot: dict,
    tool: dict,
    surface: dict,
    limits: dict,
    report: dict,
) -> None:
    """Write ``plan.json`` atomically (see :meth:`JointTrajectory.to_plan_dict`)."""
    write_text_atomic(
        Path(path), plan_to_json(traj.to_plan_dict(robot, tool, surface, limits, report))
    )


def plan_csv_columns(joint_names: tuple[str, ...] | list[str]) -> list[str]:
    """CSV header: time_from_start, contact, all <joint>_pos, all <joint>_vel, all <joint>_acc."""
    cols = ["time_from_start", "contact"]
    for suffix in ("pos", "vel", "acc"):
        cols.extend(f"{j}_{suffix}" for j in joint_names)
    return cols


def plan_to_csv(traj: JointTrajectory) -> str:
    """The trajectory as CSV text, floats with FLOAT_DECIMALS decimals (byte-stable)."""

    def fmt(x: float) -> str:
        return f"{round(float(x), FLOAT_DECIMALS) + 0.0:.{FLOAT_DECIMALS}f}"

    buf = io.StringIO()
    buf.write(",".join(plan_csv_columns(traj.joint_names)) + "\n")
    for t, c, p, v, a in zip(
        traj.time, traj.contact, traj.positions, traj.velocities, traj.accelerations, strict=True
    ):
        row = [fmt(t), str(int(c))] + [fmt(x) for x in (*p, *v, *a)]
        buf.write(",".join(row) + "\n")
    return buf.getvalue()


def save_plan_csv(traj: JointTrajectory, path: str | Path) -> None:
    """Write ``plan.csv`` atomically."""
    write_text_atomic(Path(path), plan_to_csv(traj))


def _numbers(value: Any, n: int, src: str, where: str) -> list[float]:
    if (
        not isinstance(value, list)
        or len(value) != n
        or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
    ):
        raise InvalidConfig(f"must be a list of {n} numbers", source=src, field=where)
    if not all(math.isfinite(v) for v in value):
        raise InvalidConfig("contains NaN or Inf", source=src, field=where)
    return [float(v) for v in value]


def load_plan_json(path: str | Path) -> tuple[JointTrajectory, dict[str, Any]]:
    """Read ``plan.json``: the trajectory and the other sections (everything but ``points``).

    Raises:
        InvalidConfig: naming the file and the key (e.g. ``points[3].positions``).
    """
    path = Path(path)
    src = str(path)
    try:
        plan = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InvalidConfig("file not found", source=src) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InvalidConfig(unreadable(exc), source=src) from None
    except json.JSONDecodeError as exc:
        raise InvalidConfig(f"not JSON: {exc}", source=src) from None
    except RecursionError:
        raise InvalidConfig("not a plan: JSON nested too deeply", source=src) from None
    except ValueError as exc:  # an integer of over 4300 digits (Python's conversion limit)
        raise InvalidConfig(f"unreadable number: {str(exc).split(';')[0]}", source=src) from None
    if not isinstance(plan, dict):
        raise InvalidConfig("must be a JSON object", source=src)
    if plan.get("format") != PLAN_FORMAT:
        raise InvalidConfig(
            f"must be {PLAN_FORMAT!r}, got {plan.get('format')!r}", source=src, field="format"
        )
    names = plan.get("joint_names")
    if not isinstance(names, list) or not names or not all(isinstance(j, str) for j in names):
        raise InvalidConfig("must be a non-empty list of strings", source=src, field="joint_names")
    for name, keys in SECTIONS.items():
        if not isinstance(plan.get(name), dict):
            raise InvalidConfig("missing or not a mapping", source=src, field=name)
        for key in keys:
            if key not in plan[name]:
                raise InvalidConfig("missing", source=src, field=f"{name}.{key}")
    for key in SECTIONS["limits"]:
        _numbers(plan["limits"][key], len(names), src, f"limits.{key}")
    points = plan.get("points")
    if not isinstance(points, list) or not points:
        raise InvalidConfig("must be a non-empty list", source=src, field="points")
    n = len(names)
    t, q, v, a, c = [], [], [], [], []
    for i, pt in enumerate(points):
        if not isinstance(pt, dict):
            raise InvalidConfig("must be a mapping", source=src, field=f"points[{i}]")
        for key in POINT_KEYS:
            if key not in pt:
                raise InvalidConfig("missing", source=src, field=f"points[{i}].{key}")
        t.append(_numbers([pt["time_from_start"]], 1, src, f"points[{i}].time_from_start")[0])
        q.append(_numbers(pt["positions"], n, src, f"points[{i}].positions"))
        v.append(_numbers(pt["velocities"], n, src, f"points[{i}].velocities"))
        a.append(_numbers(pt["accelerations"], n, src, f"points[{i}].accelerations"))
        if not isinstance(pt["contact"], bool):
            raise InvalidConfig("must be true or false", source=src, field=f"points[{i}].contact")
        c.append(pt["contact"])
    tt = np.asarray(t)
    if tt[0] != 0.0 or np.any(np.diff(tt) <= 0.0):
        raise InvalidConfig(
            "must start at 0 and increase strictly", source=src, field="points.time_from_start"
        )
    if len(tt) > 2:
        steps = np.diff(tt)
        if np.max(np.abs(steps - steps[0])) > TIME_STEP_TOL * max(steps[0], 1.0):
            raise InvalidConfig(
                "points must come at a fixed period", source=src, field="points.time_from_start"
            )
    traj = JointTrajectory(
        joint_names=tuple(names),
        time=tt,
        positions=np.asarray(q),
        velocities=np.asarray(v),
        accelerations=np.asarray(a),
        contact=np.asarray(c, dtype=bool),
        meta={"source": src},
    )
    header = {k: val for k, val in plan.items() if k != "points"}
    return traj, header
