"""Cleaning tools: footprint, class and contact-frame offset, read from ``robots/tools.yaml``.

A tool's footprint is a ``width`` x ``depth`` rectangle centred on its contact
point, ``width`` across the working direction (the contact frame's x axis) and
``depth`` along it. The ``offset`` is the contact frame's pose in the gripper
frame, ``[x, y, z, qx, qy, qz, qw]`` (metres, unit quaternion).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import yaml

from extraction.io_read import unreadable
from extraction.io_yaml import load_yaml

from .errors import InvalidConfig

if TYPE_CHECKING:
    from extraction import CleaningPattern

#: The two tool classes of the paper (Sec. III-E).
TOOL_CLASSES = ("unidirectional", "omnidirectional")
#: Keys every tool entry must have, in the order they are documented.
TOOL_KEYS = ("class", "width", "depth", "offset", "max_speed")
#: Largest accepted deviation of the offset quaternion from unit norm [-]; beyond it the
#: file is more likely wrong than rounded, so it is rejected rather than normalized.
QUATERNION_NORM_TOLERANCE = 1e-3
#: Largest plausible footprint dimension [m]: a value above it is probably millimetres.
MAX_FOOTPRINT = 2.0
#: Tool used when none is named, by the pattern's class (``cleanplan plan``, ``synthesize``,
#: ``batch``).
DEFAULT_TOOL = {"unidirectional": "sweeper", "omnidirectional": "sponge"}


@dataclass(frozen=True, eq=False)
class Tool:
    """One cleaning tool as held by the gripper.

    Attributes:
        name: the tool's name (a key of ``robots/tools.yaml``).
        tool_class: ``"unidirectional"`` or ``"omnidirectional"``.
        width: footprint across the working direction [m], > 0.
        depth: footprint along the working direction [m], > 0.
        offset: contact-frame pose in the gripper frame, ``[x, y, z, qx, qy, qz, qw]``,
            shape (7,) [m, unit quaternion]; read-only.
        max_speed: cleaning-speed cap of the contact point along the surface [m/s], > 0.
    """

    name: str
    tool_class: str
    width: float
    depth: float
    offset: np.ndarray
    max_speed: float

    def __post_init__(self) -> None:
        off = np.array(self.offset, dtype=float)
        if off.shape != (7,):
            raise ValueError(f"Tool.offset must have shape (7,), got {off.shape}")
        off.setflags(write=False)
        object.__setattr__(self, "offset", off)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Tool):
            return NotImplemented
        return (self.name, self.tool_class, self.width, self.depth, self.max_speed) == (
            other.name,
            other.tool_class,
            other.width,
            other.depth,
            other.max_speed,
        ) and bool(np.array_equal(self.offset, other.offset))

    def __hash__(self) -> int:
        return hash((self.name, self.tool_class, self.width, self.depth, self.max_speed))


def _default_tools_file() -> Any:
    return resources.files("planner.robots") / "tools.yaml"


#: Slowest plausible cleaning speed of a tool [m/s] (people wipe at 0.05-0.5 m/s).
MIN_TOOL_SPEED = 0.01


def _positive(value: Any, source: str, field: str, unit: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise InvalidConfig(
            f"expected a number [{unit}], got {value!r}", source=source, field=field
        )
    v = float(value)
    if not (math.isfinite(v) and v > 0):
        raise InvalidConfig(
            f"must be a positive finite number [{unit}], got {value!r}", source=source, field=field
        )
    return v


def _parse_tool(name: str, entry: Any, source: str) -> Tool:
    prefix = f"tools.{name}"
    if not isinstance(entry, dict):
        raise InvalidConfig(
            f"expected a mapping with keys {', '.join(TOOL_KEYS)}", source=source, field=prefix
        )
    unknown = sorted(set(entry) - set(TOOL_KEYS))
    if unknown:
        raise InvalidConfig(
            f"unknown key(s) {unknown}", source=source, field=f"{prefix}.{unknown[0]}"
        )
    for key in TOOL_KEYS:
        if key not in entry:
            raise InvalidConfig("missing key", source=source, field=f"{prefix}.{key}")
    tool_class = entry["class"]
    if tool_class not in TOOL_CLASSES:
        raise InvalidConfig(
            f"must be one of {', '.join(TOOL_CLASSES)}, got {tool_class!r}",
            source=source,
            field=f"{prefix}.class",
        )
    width = _positive(entry["width"], source, f"{prefix}.width", "m")
    depth = _positive(entry["depth"], source, f"{prefix}.depth", "m")
    for key, v in (("width", width), ("depth", depth)):
        if v > MAX_FOOTPRINT:
            raise InvalidConfig(
                f"{v} m is larger than {MAX_FOOTPRINT} m; give metres, not millimetres",
                source=source,
                field=f"{prefix}.{key}",
            )
    max_speed = _positive(entry["max_speed"], source, f"{prefix}.max_speed", "m/s")
    if max_speed < MIN_TOOL_SPEED:
        raise InvalidConfig(
            f"{max_speed:.3g} m/s is under the plausible {MIN_TOOL_SPEED} m/s (a 30 cm table "
            "would take hours, and its 1 kHz proof tens of GB)",
            source=source,
            field=f"{prefix}.max_speed",
        )
    raw = entry["offset"]
    field = f"{prefix}.offset"
    if not isinstance(raw, list | tuple) or len(raw) != 7:
        raise InvalidConfig(
            f"expected a list [x, y, z, qx, qy, qz, qw], got {raw!r}", source=source, field=field
        )
    if any(isinstance(v, bool) or not isinstance(v, int | float) for v in raw):
        raise InvalidConfig(f"expected 7 numbers, got {raw!r}", source=source, field=field)
    offset = np.asarray(raw, dtype=float)
    if not np.all(np.isfinite(offset)):
        raise InvalidConfig("NaN or Inf in offset", source=source, field=field)
    qnorm = float(np.linalg.norm(offset[3:]))
    if abs(qnorm - 1.0) > QUATERNION_NORM_TOLERANCE:
        raise InvalidConfig(
            f"quaternion (qx, qy, qz, qw) must have unit norm, got norm {qnorm:.6f}",
            source=source,
            field=field,
        )
    offset[3:] /= qnorm
    return Tool(
        name=name,
        tool_class=tool_class,
        width=width,
        depth=depth,
        offset=offset,
        max_speed=max_speed,
    )


def load_tools(path: str | Path | None = None) -> dict[str, Tool]:
    """Read every tool of a tools YAML file (default: the shipped ``robots/tools.yaml``).

    Returns:
        name -> :class:`Tool`, in file order.

    Raises:
        InvalidConfig: missing file, bad YAML, or a bad entry; ``field`` is
            ``tools.<name>.<key>``.
    """
    file = _default_tools_file() if path is None else Path(path)
    source = str(file)
    try:
        text = file.read_text()
    except FileNotFoundError:
        raise InvalidConfig("file not found", source=source) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InvalidConfig(unreadable(exc), source=source) from None
    try:
        data = load_yaml(text)
    except yaml.YAMLError as exc:
        raise InvalidConfig(
            f"malformed YAML: {' '.join(str(exc).split())}", source=source
        ) from None
    except RecursionError:
        raise InvalidConfig("not a tools file: YAML nested too deeply", source=source) from None
    except ValueError as exc:  # an integer of over 4300 digits (Python's conversion limit)
        raise InvalidConfig(f"unreadable number: {str(exc).split(';')[0]}", source=source) from None
    if not isinstance(data, dict) or "tools" not in data:
        raise InvalidConfig("expected a mapping with a 'tools' key", source=source, field="tools")
    entries = data["tools"]
    if not isinstance(entries, dict) or not entries:
        raise InvalidConfig(
            "expected a non-empty mapping of tool name -> entry", source=source, field="tools"
        )
    return {str(name): _parse_tool(str(name), entry, source) for name, entry in entries.items()}


def get_tool(name: str, path: str | Path | None = None) -> Tool:
    """The tool called ``name`` from :func:`load_tools` ``(path)``.

    Raises:
        InvalidConfig: the file is bad, or no tool has that name (the message lists the
            known names).
    """
    tools = load_tools(path)
    if name not in tools:
        source = str(_default_tools_file() if path is None else path)
        raise InvalidConfig(
            f"unknown tool {name!r}; known tools: {', '.join(tools)}",
            source=source,
            field=f"tools.{name}",
        )
    return tools[name]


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
