"""``--set`` overrides: ``NAME=VALUE`` for one params dataclass, ``GROUP.NAME=VALUE`` for plan.

Each name is checked against the fields of the frozen params dataclass and each value
is parsed by the type of the field's default; anything else is a :class:`UsageError`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

from .errors import UsageError

#: The group of the loader's checks in ``--set`` and a job's ``set`` (``load.NAME=VALUE``).
LOAD_PREFIX = "load."


def parse_load_set(pairs: Sequence[str]) -> Any:
    """``LoadParams`` from the ``load.NAME=VALUE`` entries of ``pairs`` (the others are left
    to their own group); a bad name or value is a UsageError naming ``--set load.NAME``."""
    from extraction.params import LoadParams

    loading = [p.removeprefix(LOAD_PREFIX) for p in pairs if p.startswith(LOAD_PREFIX)]
    return parse_set(loading, LoadParams, "load", prefix=LOAD_PREFIX)


def parse_set(pairs: Sequence[str], params_type: type, what: str, prefix: str = "") -> Any:
    """Build a frozen params dataclass from ``NAME=VALUE`` strings, validating each name,
    and each value by the dataclass's own checks (a value out of range is a
    :class:`UsageError` naming ``--set PREFIX NAME``, e.g. ``--set ik.max_iterations``)."""
    fields = {f.name: f for f in dataclasses.fields(params_type)}
    kwargs: dict[str, Any] = {}
    for pair in pairs:
        if "=" not in pair:
            raise UsageError(f"--set expects NAME=VALUE, got {pair!r}")
        name, raw = pair.split("=", 1)
        name = name.strip().replace("-", "_")
        if name not in fields:
            raise UsageError(
                f"unknown {what} parameter {name!r}; known: {', '.join(sorted(fields))}"
            )
        default = getattr(params_type(), name)
        try:
            if default is None:  # an optional number (e.g. a margin that defaults to the robot's)
                value: Any = float(raw)
            elif isinstance(default, bool):
                if raw.lower() not in ("true", "false", "1", "0", "yes", "no"):
                    raise ValueError(raw)
                value = raw.lower() in ("true", "1", "yes")
            elif isinstance(default, int):
                value = int(raw)
            elif isinstance(default, float):
                value = float(raw)
            elif dataclasses.is_dataclass(default):
                value = _parse_struct(raw, default, f"{prefix}{name}")
            else:
                value = raw
        except ValueError:
            kind = type(default).__name__ if default is not None else "float"
            raise UsageError(f"--set {prefix}{name}: cannot parse {raw!r} as {kind}") from None
        kwargs[name] = value
    if not kwargs:
        return params_type()
    from extraction.errors import InvalidInput

    from ..errors import InvalidConfig

    try:
        return params_type(**kwargs)
    except (InvalidConfig, InvalidInput) as exc:
        field = exc.field or ""
        reason = str(exc).split(": ", 1)[-1] if field else str(exc)
        name = field.rsplit(".", 1)[-1] or ",".join(kwargs)
        raise UsageError(f"--set {prefix}{name}: {' '.join(reason.split())}") from None


def _parse_struct(raw: str, default: Any, option: str) -> Any:
    """A structured value ``KEY=VALUE,KEY=VALUE`` (e.g. ``fd_velocity=relative=0.01,
    jerk_factor=2``): ``default`` with those of its numeric fields replaced; keys left out
    keep their defaults."""
    keys = [f.name for f in dataclasses.fields(default)]
    syntax = ",".join(f"{k}=VALUE" for k in keys)
    changes: dict[str, float] = {}
    for item in raw.split(","):
        key, eq, text = item.partition("=")
        key = key.strip().replace("-", "_")
        if not eq or key not in keys:
            raise UsageError(
                f"--set {option}: expects {syntax} (keys may be left out), got {raw!r}"
            )
        if key in changes:
            raise UsageError(f"--set {option}: {key} given twice in {raw!r}")
        try:
            changes[key] = float(text)
        except ValueError:
            raise UsageError(
                f"--set {option}: cannot parse {key}={text.strip()!r} as float"
            ) from None
    return dataclasses.replace(default, **changes)


#: Message of ``--set timing.dt``: the sample period has one option, ``--rate``.
DT_BY_RATE = (
    "--set timing.dt: the sample period is set by --rate [Hz] (dt = 1 / rate; default "
    "100 Hz, 0.01 s), e.g. --rate 50 for 0.02 s"
)


def parse_plan_set(pairs: Sequence[str], smooth: bool = False) -> dict[str, Any]:
    """``--set GROUP.NAME=VALUE`` of ``cleanplan plan``: {group: params} for PlanOptions.

    ``timing.dt`` is refused (:data:`DT_BY_RATE`): ``--rate`` sets the sample period. A
    ``smoothing.`` setting needs ``smooth`` (``--smooth``): it never turns the smoothing
    NLP on by itself, and is refused rather than ignored without it."""
    from ..ik import IKParams
    from ..ik.smoothing import SmoothingParams
    from ..tiling import TilingParams
    from ..timing import TimingParams

    types = {
        "tiling": TilingParams,
        "ik": IKParams,
        "timing": TimingParams,
        "smoothing": SmoothingParams,
    }
    by_group: dict[str, list[str]] = {}
    for pair in pairs:
        if "=" not in pair:
            raise UsageError(f"--set expects GROUP.NAME=VALUE, got {pair!r}")
        group, dot, rest = pair.partition(".")
        if not dot or group not in types:
            raise UsageError(
                f"--set expects GROUP.NAME=VALUE with GROUP one of {', '.join(types)}, got {pair!r}"
            )
        if group == "timing" and rest.split("=", 1)[0].strip().replace("-", "_") == "dt":
            raise UsageError(DT_BY_RATE)
        if group == "smoothing" and not smooth:
            raise UsageError(
                f"--set {pair.split('=', 1)[0].strip()}: smoothing is off without --smooth; "
                "add --smooth to smooth with this setting"
            )
        by_group.setdefault(group, []).append(rest)
    return {g: parse_set(v, types[g], g, prefix=f"{g}.") for g, v in by_group.items()}
