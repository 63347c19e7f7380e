"""The cleaning pattern: the output of extraction and the input of the planner.

Notation (used across the project): ``a`` is the coordinate along the
application direction, ``r`` along the repetition direction, ``z`` along the
surface normal, all in metres and relative to the pattern's start. The
application and repetition axes are named as axes of the training-surface
frame (``"x"`` or ``"y"``) with a sign of +1 or -1.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .errors import InvalidInput
from .io_read import unreadable
from .plain import plain
from .surface import Surface

PATTERN_FORMAT = "cleanplan.pattern/1"
TOOL_CLASSES = ("unidirectional", "omnidirectional")
AXES = ("x", "y")
#: Where the spacing between strokes comes from: measured in the demonstration, or (for
#: strokes over one strip and scrubbing in place) the tool's footprint at synthesis.
SPACING_SOURCES = ("demonstration", "tool")


@dataclass(frozen=True)
class CleaningPattern:
    """The minimal cleaning pattern and its reproduction parameters.

    Attributes:
        tool_class: ``"unidirectional"`` or ``"omnidirectional"`` (detected).
        application_axis: training-surface axis the tool progresses along.
        application_sign: +1 or -1, the direction of progress along it.
        repetition_axis: the other axis; strokes are shifted along it.
        repetition_sign: +1 or -1, the direction in which strokes follow.
        repetitions: number of contact strokes found in the demonstration.
        repetition_spacing: median distance between strokes [m].
        points: the pattern, rows (a, r, z) relative to its start, shape (M, 3)
            [m]; a is non-decreasing in net terms (ends at a > 0).
        training_surface: the surface the demonstration was made on.
        start: surface-frame (x, y) of the first contact sample of the
            demonstration [m]; tells the starting corner.
        parameters: the thresholds used (name -> value).
        diagnostics: how the pattern was chosen (candidates, rejections).
        in_place: the pattern is one period of scrubbing in place (no net progress
            needed); synthesis tiles it with a step from the tool's footprint.
        spacing_source: ``"demonstration"`` (``repetition_spacing`` is measured) or
            ``"tool"`` (the strokes wipe one strip, or the pattern scrubs in place:
            synthesis spaces strokes by the tool's footprint; ``repetition_spacing`` is
            then the measured shift floored at a small positive value, not a spacing).
    """

    tool_class: str
    application_axis: str
    application_sign: int
    repetition_axis: str
    repetition_sign: int
    repetitions: int
    repetition_spacing: float
    points: np.ndarray
    training_surface: Surface
    start: tuple[float, float] = (0.0, 0.0)
    parameters: dict[str, Any] = field(default_factory=dict)
    diagnostics: dict[str, Any] = field(default_factory=dict)
    in_place: bool = False
    spacing_source: str = "demonstration"

    def __post_init__(self) -> None:
        pts = np.array(self.points, dtype=float)  # a copy: the caller's array stays theirs
        if pts.ndim != 2 or pts.shape[1] != 3 or pts.shape[0] < 2:
            raise InvalidInput(
                f"points must have shape (M >= 2, 3), got {pts.shape}", field="points"
            )
        if not np.all(np.isfinite(pts)):
            raise InvalidInput("points contain NaN or Inf", field="points")
        if self.tool_class not in TOOL_CLASSES:
            raise InvalidInput(
                f"must be one of {TOOL_CLASSES}, got {self.tool_class!r}", field="tool_class"
            )
        for name in ("application_axis", "repetition_axis"):
            if getattr(self, name) not in AXES:
                raise InvalidInput(f"must be 'x' or 'y', got {getattr(self, name)!r}", field=name)
        if self.application_axis == self.repetition_axis:
            raise InvalidInput(
                "application and repetition axes must differ", field="repetition_axis"
            )
        for name in ("application_sign", "repetition_sign"):
            if getattr(self, name) not in (1, -1):
                raise InvalidInput(f"must be +1 or -1, got {getattr(self, name)!r}", field=name)
        if int(self.repetitions) < 1:
            raise InvalidInput(f"must be >= 1, got {self.repetitions}", field="repetitions")
        if not (math.isfinite(self.repetition_spacing) and self.repetition_spacing > 0):
            raise InvalidInput(
                f"must be > 0 [m], got {self.repetition_spacing}", field="repetition_spacing"
            )
        if not isinstance(self.in_place, bool):
            raise InvalidInput(f"must be true or false, got {self.in_place!r}", field="in_place")
        if self.spacing_source not in SPACING_SOURCES:
            raise InvalidInput(
                f"must be one of {SPACING_SOURCES}, got {self.spacing_source!r}",
                field="spacing_source",
            )
        if not self.in_place and not pts[-1, 0] - pts[0, 0] > 0:
            raise InvalidInput(
                "pattern must progress along the application direction", field="points"
            )
        pts.setflags(write=False)
        object.__setattr__(self, "points", pts)
        object.__setattr__(self, "repetitions", int(self.repetitions))
        object.__setattr__(self, "repetition_spacing", float(self.repetition_spacing))
        object.__setattr__(self, "start", _start(self.start))

    @property
    def application_length(self) -> float:
        """Net progress of one pattern along the application direction [m]."""
        return float(self.points[-1, 0] - self.points[0, 0])

    @property
    def repetition_extent(self) -> float:
        """Peak-to-peak extent of the pattern across the application direction [m]."""
        return float(np.ptp(self.points[:, 1]))

    def to_dict(self) -> dict[str, Any]:
        """The pattern as the JSON mapping of ``docs/formats.md``."""
        return {
            "format": PATTERN_FORMAT,
            "tool_class": self.tool_class,
            "application_axis": self.application_axis,
            "application_sign": self.application_sign,
            "repetition_axis": self.repetition_axis,
            "repetition_sign": self.repetition_sign,
            "repetitions": self.repetitions,
            "repetition_spacing": round(self.repetition_spacing, 9),
            "points": [[round(float(v), 9) for v in row] for row in self.points],
            "training_surface": {
                k: [round(float(x), 9) for x in v] if isinstance(v, list) else round(float(v), 9)
                for k, v in self.training_surface.to_dict().items()
            },
            "start": [round(v, 9) for v in self.start],
            "parameters": self.parameters,
            "diagnostics": self.diagnostics,
            "in_place": self.in_place,
            "spacing_source": self.spacing_source,
        }

    @classmethod
    def from_dict(cls, data: Any, *, source: str | None = None) -> CleaningPattern:
        """Build from the JSON mapping; raises :class:`InvalidInput` naming the key."""
        if not isinstance(data, dict):
            raise InvalidInput("expected a JSON object", source=source)
        if data.get("format") != PATTERN_FORMAT:
            raise InvalidInput(
                f"expected {PATTERN_FORMAT!r}, got {data.get('format')!r}",
                source=source,
                field="format",
            )
        required = (
            "tool_class",
            "application_axis",
            "application_sign",
            "repetition_axis",
            "repetition_sign",
            "repetitions",
            "repetition_spacing",
            "points",
            "training_surface",
        )
        for key in required:
            if key not in data:
                raise InvalidInput("missing key", source=source, field=key)
        try:
            points = np.asarray(data["points"], dtype=float)
        except (TypeError, ValueError):
            raise InvalidInput(
                "expected a list of [a, r, z] rows", source=source, field="points"
            ) from None
        try:
            surface = Surface.from_dict(data["training_surface"], source=source)
        except InvalidInput as exc:
            field = "training_surface" + (f".{exc.field}" if exc.field else "")
            raise InvalidInput(str(exc).split(": ", 1)[-1], source=source, field=field) from None
        for key in ("parameters", "diagnostics"):
            if key in data and not isinstance(data[key], dict):
                raise InvalidInput(
                    f"expected a mapping, got {type(data[key]).__name__}", source=source, field=key
                )
        try:
            return cls(
                tool_class=data["tool_class"],
                application_axis=data["application_axis"],
                application_sign=data["application_sign"],
                repetition_axis=data["repetition_axis"],
                repetition_sign=data["repetition_sign"],
                repetitions=data["repetitions"],
                repetition_spacing=float(data["repetition_spacing"]),
                points=points,
                training_surface=surface,
                start=data.get("start", (0.0, 0.0)),
                parameters=dict(data.get("parameters", {})),
                diagnostics=dict(data.get("diagnostics", {})),
                in_place=data.get("in_place", False),
                spacing_source=data.get("spacing_source", "demonstration"),
            )
        except InvalidInput as exc:
            if exc.source is None:
                raise InvalidInput(
                    str(exc).split(": ", 1)[-1], source=source, field=exc.field
                ) from None
            raise
        except (TypeError, ValueError) as exc:
            raise InvalidInput(f"bad value: {exc}", source=source) from None


def _start(value: Any) -> tuple[float, float]:
    """A pattern's ``start`` as two finite floats [m], or :class:`InvalidInput` naming it."""
    bad = InvalidInput(f"expected [x, y] in metres, got {plain(value)}", field="start")
    if not isinstance(value, list | tuple | np.ndarray) or len(value) != 2:
        raise bad
    if any(isinstance(v, bool | str) for v in value):
        raise bad
    try:
        x, y = (float(v) for v in value)
    except (TypeError, ValueError):
        raise bad from None
    if not (math.isfinite(x) and math.isfinite(y)):
        raise bad
    return x, y


def save_pattern(pattern: CleaningPattern, path: str | Path) -> None:
    """Write pattern JSON atomically (sorted keys, fixed precision: byte-stable)."""
    from .io_atomic import write_text_atomic

    write_text_atomic(Path(path), json.dumps(pattern.to_dict(), indent=2, sort_keys=True) + "\n")


def load_pattern(path: str | Path) -> CleaningPattern:
    """Read pattern JSON; raises :class:`InvalidInput` naming the file and key."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise InvalidInput("file not found", source=str(path)) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InvalidInput(unreadable(exc), source=str(path)) from None
    except json.JSONDecodeError as exc:
        raise InvalidInput(f"not valid JSON: {exc}", source=str(path)) from None
    except RecursionError:
        raise InvalidInput("not a pattern: JSON nested too deeply", source=str(path)) from None
    except ValueError as exc:  # an integer of over 4300 digits (Python's conversion limit)
        raise InvalidInput(
            f"unreadable number: {str(exc).split(';')[0]}", source=str(path)
        ) from None
    return CleaningPattern.from_dict(data, source=str(path))
