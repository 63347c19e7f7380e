"""A flat rectangular surface and the transforms into and out of its frame.

Notation: the surface frame has its origin at one corner, x along the length L,
y along the width W and z along the outward normal. A point is on the surface
when ``0 <= x <= L``, ``0 <= y <= W`` and ``z = 0``. All lengths in metres,
angles in radians.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from .errors import InvalidInput
from .io_read import unreadable
from .io_yaml import ExponentNumber, load_yaml
from .numbers import finite_real, finite_reals
from .plain import plain

#: Keys a surface file must have, and the keys it may have besides.
SURFACE_REQUIRED = ("size", "origin")
SURFACE_OPTIONAL = ("yaw", "normal")
#: How messages about a surface file's keys name them.
SURFACE_KEYS_TEXT = (
    f"required: {', '.join(SURFACE_REQUIRED)}; optional: {', '.join(SURFACE_OPTIONAL)}"
)
#: Largest deviation of a file's surface normal from unit length accepted (4 decimals
#: give ~1e-4); the normal is then normalized [-]. Python callers may pass any length
#: of at least 0.5 (normalized too).
NORMAL_NORM_TOLERANCE = 1e-3


def _text(value: object) -> bool:
    """True for a YAML string that is not a number: a quoted ``"0.3"`` is refused, a plain
    ``1e9`` (:class:`~extraction.io_yaml.ExponentNumber`, a number in YAML 1.2) is taken."""
    return isinstance(value, str) and not isinstance(value, ExponentNumber)


#: Largest |yaw| read as radians [rad]: a turn, and 1 mrad more for a turn rounded up
#: (6.2832); a larger one is taken for degrees (370) and refused.
MAX_YAW = 2.0 * math.pi + 1e-3


def yaw_refusal(yaw: float) -> str | None:
    """Why ``yaw`` [rad] is refused as a yaw (more than :data:`MAX_YAW`: degrees?), or
    ``None``; for a surface's and a base pose's yaw alike."""
    if not math.isfinite(yaw):
        return f"{yaw} is not a finite angle; give radians"
    if abs(yaw) <= MAX_YAW:
        return None
    return (
        f"{yaw:g} rad is more than a turn; give radians (if that is in degrees: "
        f"{yaw:g} degrees is {math.radians(yaw):.4f} rad)"
    )


def _along_heading(normal: np.ndarray, yaw: float) -> str:
    """Why a ``normal`` along the yaw heading (cos yaw, sin yaw, 0) defines no surface x
    axis (the heading projected onto the plane), and the two yaws across the normal, whose
    heading is then the x axis itself (along the wall)."""
    heading = [round(math.cos(yaw), 6) + 0.0, round(math.sin(yaw), 6) + 0.0, 0.0]
    across = math.remainder(math.atan2(float(normal[1]), float(normal[0])) + math.pi / 2, math.tau)
    n = [round(float(v), 6) + 0.0 for v in normal]
    back = math.remainder(across + math.pi, math.tau)
    return (
        f"normal {n} lies along the yaw heading (cos yaw, sin yaw, 0) = {heading} (yaw {yaw:g}):"
        " the surface x axis is that heading projected onto the surface plane, here zero; set"
        f" another yaw, e.g. yaw: {across:.4f} or {back:.4f} (across the normal: x is that"
        " heading, along the wall)"
    )


@dataclass(frozen=True)
class Surface:
    """A flat rectangle in the world frame.

    Attributes:
        size: (L, W) along the surface's own x and y axes [m], both > 0.
        origin: world position of the corner at surface (0, 0, 0) [m].
        yaw: rotation of the surface x axis about world z [rad].
        normal: outward unit normal in the world frame; (0, 0, 1) for a
            horizontal table. The surface x axis is the projection of the heading
            (cos yaw, sin yaw, 0) onto the plane, normalized, and y = normal x x; a normal
            along the heading (a wall facing along or against it) leaves no x axis and
            is refused.
    """

    size: tuple[float, float]
    origin: tuple[float, float, float]
    yaw: float = 0.0
    normal: tuple[float, float, float] = (0.0, 0.0, 1.0)
    _rotation: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        size = finite_reals(self.size, 2)
        origin = finite_reals(self.origin, 3)
        yaw = finite_real(self.yaw)
        normal_values = finite_reals(self.normal, 3)
        if size is None or not all(v > 0 for v in size):
            raise InvalidInput(
                f"size must be two positive lengths [m], got {plain(self.size)}", field="size"
            )
        if origin is None:
            raise InvalidInput(
                f"origin must be three finite numbers [m], got {plain(self.origin)}", field="origin"
            )
        if yaw is None:
            raise InvalidInput(
                f"yaw must be a finite number [rad], got {plain(self.yaw)}", field="yaw"
            )
        normal = np.array(normal_values if normal_values is not None else [0.0, 0.0, 0.0])
        if normal_values is None or np.linalg.norm(normal) < 0.5:
            raise InvalidInput(
                f"normal must be a unit 3-vector, got {plain(self.normal)}", field="normal"
            )
        normal = normal / np.linalg.norm(normal)
        heading = np.array([math.cos(yaw), math.sin(yaw), 0.0])
        x = heading - normal * float(heading @ normal)
        if np.linalg.norm(x) < 1e-6:
            raise InvalidInput(_along_heading(normal, yaw), field="normal")
        x /= np.linalg.norm(x)
        y = np.cross(normal, x)
        object.__setattr__(self, "size", size)
        object.__setattr__(self, "origin", origin)
        object.__setattr__(self, "yaw", yaw)
        object.__setattr__(self, "normal", tuple(float(v) for v in normal))
        rot = np.column_stack([x, y, normal])
        rot.setflags(write=False)
        object.__setattr__(self, "_rotation", rot)

    @property
    def rotation(self) -> np.ndarray:
        """World-from-surface rotation, shape (3, 3); columns are the surface x, y, z axes."""
        return self._rotation

    @property
    def area(self) -> float:
        """Surface area L * W [m^2]."""
        return self.size[0] * self.size[1]

    def to_surface(self, points: np.ndarray) -> np.ndarray:
        """World points, shape (N, 3) [m] -> surface-frame points, shape (N, 3) [m]."""
        p = np.asarray(points, dtype=float)
        return (p - np.asarray(self.origin)) @ self._rotation

    def to_world(self, points: np.ndarray) -> np.ndarray:
        """Surface-frame points, shape (N, 3) [m] -> world points, shape (N, 3) [m]."""
        p = np.asarray(points, dtype=float)
        return p @ self._rotation.T + np.asarray(self.origin)

    def contains(self, points_surface: np.ndarray, tol: float = 0.0) -> np.ndarray:
        """Mask, shape (N,), of surface-frame points with 0-tol <= x <= L+tol, same for y [m]."""
        p = np.atleast_2d(np.asarray(points_surface, dtype=float))
        L, W = self.size
        return (p[:, 0] >= -tol) & (p[:, 0] <= L + tol) & (p[:, 1] >= -tol) & (p[:, 1] <= W + tol)

    def to_dict(self) -> dict:
        """The surface as the YAML / JSON mapping of ``docs/formats.md``."""
        out: dict = {"size": list(self.size), "origin": list(self.origin), "yaw": self.yaw}
        if self.normal != (0.0, 0.0, 1.0):
            out["normal"] = list(self.normal)
        return out

    @classmethod
    def from_dict(cls, data: object, *, source: str | None = None) -> Surface:
        """Build from a mapping with keys size, origin, optional yaw and normal.

        Raises:
            InvalidInput: naming ``source`` and the offending key.
        """
        if not isinstance(data, dict):
            raise InvalidInput(
                f"expected a mapping of surface keys ({SURFACE_KEYS_TEXT})", source=source
            )
        missing = [k for k in SURFACE_REQUIRED if k not in data]
        if missing:
            raise InvalidInput(
                f"missing required key(s) {', '.join(missing)} ({SURFACE_KEYS_TEXT})",
                source=source,
                field=missing[0],
            )
        unknown = set(data) - {*SURFACE_REQUIRED, *SURFACE_OPTIONAL}
        if unknown:
            raise InvalidInput(
                f"unknown key(s) {sorted(unknown)} ({SURFACE_KEYS_TEXT})",
                source=source,
                field=sorted(unknown)[0],
            )
        kwargs: dict = {}
        for key, n in (("size", 2), ("origin", 3), ("normal", 3)):
            if key not in data:
                continue
            value = data[key]
            if not isinstance(value, list | tuple) or len(value) != n:
                raise InvalidInput(
                    f"expected a list of {n} numbers, got {value!r}", source=source, field=key
                )
            if any(isinstance(v, bool) or _text(v) for v in value):  # YAML's "0.3" is text
                raise InvalidInput(f"expected numbers, got {value!r}", source=source, field=key)
            try:
                kwargs[key] = tuple(float(v) for v in value)
            except (TypeError, ValueError):
                raise InvalidInput(
                    f"expected numbers, got {value!r}", source=source, field=key
                ) from None
        if "normal" in kwargs:
            length = math.sqrt(sum(v * v for v in kwargs["normal"]))
            if not abs(length - 1.0) <= NORMAL_NORM_TOLERANCE:
                raise InvalidInput(
                    f"expected the outward unit normal (length within {NORMAL_NORM_TOLERANCE} "
                    f"of 1), got {list(kwargs['normal'])} (length {length:.6g})",
                    source=source,
                    field="normal",
                )
        if "yaw" in data:
            try:
                if isinstance(data["yaw"], bool) or _text(data["yaw"]):
                    raise TypeError
                kwargs["yaw"] = float(data["yaw"])
            except (TypeError, ValueError):
                raise InvalidInput(
                    f"expected a number [rad], got {data['yaw']!r}", source=source, field="yaw"
                ) from None
            refusal = yaw_refusal(kwargs["yaw"])
            if refusal:
                raise InvalidInput(refusal, source=source, field="yaw")
        if "size" in kwargs and 50.0 < max(kwargs["size"]) < math.inf:  # inf: Surface's
            raise InvalidInput(
                f"size {kwargs['size']} looks like millimetres; give metres",
                source=source,
                field="size",
            )
        try:
            return cls(**kwargs)
        except InvalidInput as exc:
            raise InvalidInput(
                str(exc).split(": ", 1)[-1], source=source, field=exc.field
            ) from None


def load_surface(path: str | Path) -> Surface:
    """Read a surface YAML file (see ``docs/formats.md``).

    Raises:
        InvalidInput: missing file, bad YAML, or a bad key (named in the message).
    """
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise InvalidInput("file not found", source=str(path)) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InvalidInput(unreadable(exc), source=str(path)) from None
    try:
        data = load_yaml(text)
    except yaml.YAMLError as exc:
        line = getattr(getattr(exc, "problem_mark", None), "line", None)
        raise InvalidInput(
            "malformed YAML", source=str(path), row=None if line is None else line + 1
        ) from None
    except RecursionError:
        raise InvalidInput("not a surface: YAML nested too deeply", source=str(path)) from None
    except ValueError as exc:  # an integer of over 4300 digits (Python's conversion limit)
        raise InvalidInput(
            f"unreadable number: {str(exc).split(';')[0]}", source=str(path)
        ) from None
    return Surface.from_dict(data, source=str(path))
