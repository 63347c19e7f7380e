"""The surface path: contact-frame poses in the world, with contact flags and stroke ids.

This is the output of :mod:`planner.tiling` and the input of :mod:`planner.ik`.
Poses are of the tool's contact frame (z along the surface normal, pointing
from the surface into the tool; x along the working direction).
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from extraction import Surface
from extraction.io_atomic import write_text_atomic
from extraction.io_read import unreadable

from .errors import InvalidConfig

PATH_COLUMNS = ("x", "y", "z", "qx", "qy", "qz", "qw", "contact", "stroke")


@dataclass(frozen=True)
class SurfacePath:
    """A tiled path over a target surface.

    Attributes:
        position: contact-point positions in the world frame, shape (N, 3) [m].
        orientation: contact-frame orientations (x, y, z, w), shape (N, 4).
        contact: True where the tool must touch the surface, shape (N,).
        stroke: stroke index per sample, -1 on lifts and transfers, shape (N,).
        surface: the target surface (``None`` when read from a bare CSV).
        tool_class: ``"unidirectional"`` or ``"omnidirectional"`` (or ``None``).
    """

    position: np.ndarray
    orientation: np.ndarray
    contact: np.ndarray
    stroke: np.ndarray
    surface: Surface | None = None
    tool_class: str | None = None

    def __post_init__(self) -> None:
        # copies: the caller's arrays stay theirs (writable, and unchanged by the path)
        p = np.array(self.position, dtype=float)
        q = np.array(self.orientation, dtype=float)
        c = np.array(self.contact, dtype=bool)
        s = np.array(self.stroke, dtype=int)
        n = p.shape[0] if p.ndim else 0
        if p.shape != (n, 3) or q.shape != (n, 4) or c.shape != (n,) or s.shape != (n,):
            raise InvalidConfig(
                f"SurfacePath shapes: position {p.shape}, orientation {q.shape}, "
                f"contact {c.shape}, stroke {s.shape}"
            )
        for name, arr in (("position", p), ("orientation", q), ("contact", c), ("stroke", s)):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    def __len__(self) -> int:
        return int(self.position.shape[0])

    @property
    def n_strokes(self) -> int:
        """Number of distinct strokes (stroke ids >= 0)."""
        return int(self.stroke.max()) + 1 if np.any(self.stroke >= 0) else 0

    def stroke_slices(self) -> list[slice]:
        """Index slices of each stroke's samples, in stroke order."""
        out = []
        for k in range(self.n_strokes):
            idx = np.flatnonzero(self.stroke == k)
            out.append(slice(int(idx[0]), int(idx[-1]) + 1))
        return out


def path_to_csv(path: SurfacePath) -> str:
    """The path as CSV text with the columns of ``docs/formats.md`` (byte-stable)."""
    buf = io.StringIO()
    buf.write(",".join(PATH_COLUMNS) + "\n")
    for p, q, c, s in zip(path.position, path.orientation, path.contact, path.stroke, strict=True):
        buf.write(
            ",".join(f"{v:.9f}" for v in p)
            + ","
            + ",".join(f"{v:.9f}" for v in q)
            + f",{int(c)},{int(s)}\n"
        )
    return buf.getvalue()


def save_path(path: SurfacePath, file: str | Path) -> None:
    """Write the path CSV atomically."""
    write_text_atomic(Path(file), path_to_csv(path))


#: Largest | |q| - 1 | of a path CSV's quaternion [-]; written with 9 decimals, a unit
#: quaternion is unit to 1e-8, so 1e-3 catches only real errors (a zero or w-only row).
PATH_QUATERNION_TOLERANCE = 1e-3
#: Most waypoints a path CSV may hold [-]: 100x the largest tiling output
#: (planner.tiling.MAX_WAYPOINTS), so a reader never loads an absurd file whole.
MAX_PATH_ROWS = 10_000_000


def _check_row(vals: list[float], row: int, source: str) -> None:
    """Raise :class:`InvalidConfig` naming the row and column of a bad value of a path CSV:
    ``contact`` must be 0 or 1, ``stroke`` an integer >= -1, the quaternion of unit norm."""
    contact, stroke = vals[7], vals[8]
    if contact not in (0.0, 1.0):
        raise InvalidConfig(
            f"row {row}: must be 0 or 1, got {contact:g}", source=source, field="contact"
        )
    if stroke != int(stroke) or stroke < -1:
        raise InvalidConfig(
            f"row {row}: must be an integer >= -1, got {stroke:g}", source=source, field="stroke"
        )
    norm = math.sqrt(sum(v * v for v in vals[3:7]))
    if abs(norm - 1.0) > PATH_QUATERNION_TOLERANCE:
        raise InvalidConfig(
            f"row {row}: quaternion norm {norm:.6g}, expected 1", source=source, field="qx,qy,qz,qw"
        )


def load_path(file: str | Path, surface: Surface | None = None) -> SurfacePath:
    """Read a path CSV; raises :class:`InvalidConfig` naming the file, row and column."""
    file = Path(file)
    try:
        text = file.read_text()
    except FileNotFoundError:
        raise InvalidConfig("file not found", source=str(file)) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InvalidConfig(unreadable(exc), source=str(file)) from None
    reader = csv.reader(io.StringIO(text))
    header = next(reader, None)
    if header is None:
        raise InvalidConfig("empty file", source=str(file))
    header = [h.strip() for h in header]
    if tuple(header) != PATH_COLUMNS:
        raise InvalidConfig(
            f"header must be {','.join(PATH_COLUMNS)}, got {','.join(header)}", source=str(file)
        )
    rows = []
    for i, row in enumerate(reader, start=2):
        if len(row) != len(PATH_COLUMNS):
            raise InvalidConfig(
                f"row {i}: expected {len(PATH_COLUMNS)} values, got {len(row)}", source=str(file)
            )
        try:
            vals = [float(v) for v in row]
        except ValueError:
            raise InvalidConfig(f"row {i}: not a number", source=str(file)) from None
        if not all(np.isfinite(vals)):
            raise InvalidConfig(f"row {i}: NaN or Inf", source=str(file))
        _check_row(vals, i, str(file))
        rows.append(vals)
        if len(rows) > MAX_PATH_ROWS:
            raise InvalidConfig(
                f"more than {MAX_PATH_ROWS} waypoints (MAX_PATH_ROWS)", source=str(file)
            )
    if not rows:
        raise InvalidConfig("no rows after the header", source=str(file))
    arr = np.asarray(rows)
    arr[:, 3:7] /= np.linalg.norm(arr[:, 3:7], axis=1, keepdims=True)
    return SurfacePath(
        position=arr[:, 0:3],
        orientation=arr[:, 3:7],
        contact=arr[:, 7] > 0.5,
        stroke=arr[:, 8].astype(int),
        surface=surface,
    )
