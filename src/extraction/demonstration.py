"""A recorded demonstration: contact-frame poses over time, in the world frame."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .errors import InvalidInput


@dataclass(frozen=True)
class Demonstration:
    """One kinesthetic demonstration.

    Attributes:
        t: sample times, shape (N,), strictly increasing [s].
        position: contact-point positions in the world frame, shape (N, 3) [m].
        orientation: contact-frame orientations, unit quaternions (x, y, z, w),
            shape (N, 4).
        source: where it was read from (a file path, or ``"<memory>"``).
        extras: other per-sample columns (for example force), each shape (N,).
    """

    t: np.ndarray
    position: np.ndarray
    orientation: np.ndarray
    source: str = "<memory>"
    extras: dict[str, np.ndarray] = field(default_factory=dict)

    def __post_init__(self) -> None:
        # copies: the caller's arrays stay theirs (writable, and changing them later does
        # not change the demonstration)
        t = np.array(self.t, dtype=float)
        p = np.array(self.position, dtype=float)
        q = np.array(self.orientation, dtype=float)
        n = t.shape[0] if t.ndim else 0
        if t.ndim != 1 or p.shape != (n, 3) or q.shape != (n, 4):
            raise InvalidInput(
                f"Demonstration shapes: t {t.shape}, position {p.shape}, orientation {q.shape}; "
                "expected (N,), (N, 3), (N, 4)",
                source=self.source,
            )
        extras = {}
        for name, values in dict(self.extras).items():
            column = np.array(values)
            if column.shape != (n,):
                raise InvalidInput(
                    f"extra column {name!r} has shape {column.shape}, expected ({n},)",
                    source=self.source,
                    field=str(name),
                )
            column.setflags(write=False)
            extras[name] = column
        for arr in (t, p, q):
            arr.setflags(write=False)
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "position", p)
        object.__setattr__(self, "orientation", q)
        object.__setattr__(self, "extras", extras)

    def __len__(self) -> int:
        return int(self.t.shape[0])

    @property
    def duration(self) -> float:
        """Time from first to last sample [s]."""
        return float(self.t[-1] - self.t[0]) if len(self) else 0.0


#: Columns of the demonstration CSV, in order (``docs/formats.md``).
DEMO_COLUMNS = ("t", "x", "y", "z", "qx", "qy", "qz", "qw")


def demonstration_to_csv(demo: Demonstration) -> str:
    """The demonstration as CSV text (header + one row per sample, byte-stable).

    Extras are appended as further columns, in sorted name order.
    """
    names = sorted(demo.extras)
    lines = [",".join(DEMO_COLUMNS + tuple(names))]
    extra = [np.asarray(demo.extras[n], dtype=float) for n in names]
    for i in range(len(demo)):
        row = [f"{demo.t[i]:.6f}"]
        row += [f"{v:.9f}" for v in demo.position[i]]
        row += [f"{v:.9f}" for v in demo.orientation[i]]
        row += [f"{e[i]:.6f}" for e in extra]
        lines.append(",".join(row))
    return "\n".join(lines) + "\n"


def save_demonstration_csv(demo: Demonstration, path) -> None:
    """Write the demonstration CSV atomically to ``path``."""
    from pathlib import Path

    from .io_atomic import write_text_atomic

    write_text_atomic(Path(path), demonstration_to_csv(demo))
