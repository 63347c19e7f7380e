"""Checks of the values of one job, each naming the job and the field on failure.

Each check takes ``fail(message, key) -> JobsFileError`` from the caller, which knows
the job's label, and raises what it returns.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..errors import InvalidConfig

__all__ = [
    "bases",
    "check_pattern",
    "check_robot",
    "check_surface",
    "check_tool",
    "existing_file",
    "number",
    "optional",
]


def existing_file(
    value: Any, base_dir: Path, fail: Any, key: str, *, allow_dir: bool = False
) -> Path:
    """``value`` as an absolute path (relative to ``base_dir``) of an existing file (or folder)."""
    if not isinstance(value, str) or not value:
        raise fail(f"expected a file path, got {value!r}", key)
    p = Path(value).expanduser()
    p = p if p.is_absolute() else base_dir / p
    try:
        found = p.is_file() or (allow_dir and p.is_dir())
    except OSError as exc:  # e.g. a name too long for the file system
        raise fail(f"cannot use {value[:80]!r}: {exc.strerror or exc}", key) from None
    if not found:
        raise fail(f"file not found: {value}", key)
    return p.resolve()


def optional(entry: dict, key: str, kind: type, fail: Any) -> Any:
    """``entry[key]`` when of type ``kind``, ``None`` when absent."""
    value = entry.get(key)
    if value is not None and not isinstance(value, kind):
        raise fail(f"expected a {kind.__name__}, got {value!r}", key)
    return value


def number(entry: dict, key: str, fail: Any, *, positive: bool) -> float | None:
    """``entry[key]`` as a finite float (> 0 when ``positive``), ``None`` when absent."""
    value = entry.get(key)
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise fail(f"expected a finite number, got {value!r}", key)
    if positive and value <= 0:
        raise fail(f"must be > 0, got {value!r}", key)
    return float(value)


def bases(value: Any, n: int, fail: Any) -> tuple[tuple[float, float, float] | None, ...]:
    """``bases``: one [x, y, yaw] for every surface, or a list with one (or null) per surface."""
    if value is None:
        return (None,) * n
    if is_pose(value):
        return (tuple(float(v) for v in value),) * n  # type: ignore[return-value]
    if (
        not isinstance(value, list)
        or len(value) != n
        or not all(v is None or is_pose(v) for v in value)
    ):
        raise fail(
            f"expected [x, y, yaw] [m, m, rad], or a list of {n} such poses (null: the robot's) "
            f"one per surface, got {value!r}",
            "bases",
        )
    return tuple(None if v is None else tuple(float(x) for x in v) for v in value)  # type: ignore[misc]


def is_pose(value: Any) -> bool:
    return (
        isinstance(value, list)
        and len(value) == 3
        and all(
            not isinstance(v, bool) and isinstance(v, int | float) and math.isfinite(v)
            for v in value
        )
    )


def check_surface(path: Path, fail: Any, key: str) -> None:
    """Load the surface file, turning its InvalidInput into a job error."""
    from extraction import load_surface
    from extraction.errors import InvalidInput

    try:
        load_surface(path)
    except InvalidInput as exc:
        raise fail(str(exc), key) from None


def check_pattern(path: Path, fail: Any) -> None:
    """Load the pattern file, turning its InvalidInput into a job error."""
    from extraction import load_pattern
    from extraction.errors import InvalidInput

    try:
        load_pattern(path)
    except InvalidInput as exc:
        raise fail(str(exc), "pattern") from None


def check_tool(name: str, fail: Any, known: list[str]) -> None:
    """``known``: the bundled tool names, filled on first use (the file is read once)."""
    from ..tools import load_tools

    if not known:
        known.extend(load_tools())
    if name not in known:
        raise fail(f"unknown tool {name!r}; known: {', '.join(known)}", "tool")


def check_placement(
    robot: Path | None,
    torso: float | None,
    poses: tuple[tuple[float, float, float] | None, ...],
    surfaces: tuple[Path, ...],
    fail: Any,
    models: dict,
) -> None:
    """The torso height within its URDF range and each surface's base footprint clear of
    its table: the refusals of ``cleanplan plan --torso`` and ``--base``, with their
    messages, made when the jobs file is read rather than when the job runs.

    Args:
        robot: the job's robot file, or ``None`` (the bundled PR2).
        torso: the job's torso height [m], or ``None`` (the robot file's).
        poses: per surface, the job's base pose [x, y, yaw], or ``None`` (the robot file's).
        surfaces: the job's surface files (already checked).
        models: robot models by (robot, torso), shared by the jobs of one file (a model
            takes ~0.1 s to build).
    """
    import numpy as np

    from extraction import load_surface

    from ..reach.footprint import require_base_clear_of_table
    from ..robot import load_robot

    key = (robot, torso)
    if key not in models:
        try:
            models[key] = load_robot(robot, torso=torso)
        except InvalidConfig as exc:
            field = "torso" if getattr(exc, "field", None) == "torso" else "robot"
            message = str(exc).split(": ", 1)[-1] if field == "torso" else str(exc)
            raise fail(message, field) from None
    model = models[key]
    for pose, path in zip(poses, surfaces, strict=True):
        try:
            require_base_clear_of_table(
                model.base_pose if pose is None else np.array(pose, float),
                model.footprint,
                load_surface(path),
            )
        except InvalidConfig as exc:
            whose = "the robot file's base pose" if pose is None else "base pose"
            message = str(exc).split(": ", 1)[-1].replace("base pose", whose, 1)
            raise fail(f"surface {path.name}: {message}", "bases") from None


def check_robot(path: Path, fail: Any) -> None:
    """Build the robot model of the file, turning its InvalidConfig into a job error."""
    from ..robot import load_robot

    try:
        load_robot(path)
    except InvalidConfig as exc:
        raise fail(str(exc), "robot") from None


#: The groups of a job's ``set``: the plan's (as ``cleanplan plan --set``) and ``load.``,
#: the loader's checks of the job's demonstration (as ``cleanplan extract --set``).
JOB_SET_GROUPS = ("tiling", "ik", "timing", "load")


def plan_settings(value: Any, fail: Any) -> tuple[str, ...]:
    """A job's ``set``: a list of ``GROUP.NAME=VALUE`` strings, each checked as
    ``cleanplan plan --set`` checks it (``tiling.``, ``ik.``, ``timing.``; no
    ``smoothing.``, which needs ``--smooth``) or, for ``load.``, as ``cleanplan extract
    --set`` does; ``()`` when absent."""
    if value is None:
        return ()
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise fail(f"expected a list of GROUP.NAME=VALUE strings, got {value!r}", "set")
    from ..cli.errors import UsageError
    from ..cli.settings import parse_plan_set

    entries = [v.strip() for v in value]
    for entry in entries:
        group = entry.partition(".")[0]
        if group == "smoothing":
            raise fail(f"{entry!r}: a batch does not smooth (cleanplan plan --smooth)", "set")
        if "=" in entry and group not in JOB_SET_GROUPS:
            raise fail(
                f"expected GROUP.NAME=VALUE with GROUP one of {', '.join(JOB_SET_GROUPS)}, "
                f"got {entry!r}",
                "set",
            )
    try:
        parse_plan_set(plan_pairs(entries))
        load_params(entries)
    except UsageError as exc:
        raise fail(str(exc).removeprefix("--set "), "set") from None
    return tuple(entries)


def plan_pairs(settings: Sequence[str]) -> list[str]:
    """The plan's entries of a job's ``set`` (every group but ``load.``)."""
    return [v for v in settings if not v.startswith("load.")]


def load_params(settings: Sequence[str]) -> Any:
    """``LoadParams`` from the ``load.`` entries of a job's ``set`` (UsageError on a bad one)."""
    from ..cli.settings import parse_load_set

    return parse_load_set(settings)
