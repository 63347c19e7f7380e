"""The one exception hierarchy of :mod:`planner`.

Each exception carries the data needed to act on it and an ``exit_code`` for
the command-line interface (see ``docs/formats.md``).
"""

from __future__ import annotations

from typing import Any


class PlanningError(Exception):
    """Base class of every error raised by :mod:`planner`."""

    exit_code: int = 1


class InvalidConfig(PlanningError):
    """A robot, tool, surface or jobs file is malformed (exit 2).

    Attributes:
        source: the file, or ``None``.
        field: the key that is wrong, or ``None``.
    """

    exit_code = 2

    def __init__(
        self, message: str, *, source: str | None = None, field: str | None = None
    ) -> None:
        self.source = source
        self.field = field
        where = [w for w in (source, None if field is None else f"field '{field}'") if w]
        super().__init__(f"{', '.join(where)}: {message}" if where else message)


class Infeasible(PlanningError):
    """The problem is well formed but cannot be solved within limits (exit 4)."""

    exit_code = 4


class UnreachableWaypoint(Infeasible):
    """A waypoint cannot be reached within joint limits and tolerances.

    Attributes:
        index: waypoint index in the surface path.
        stroke: stroke index (-1 on lifts and transfers).
        position: world position of the waypoint [m], shape (3,).
        joint: name of the binding joint, or ``None`` when it is out of reach.
        residual: remaining task error when the solver stopped [m or rad].
    """

    def __init__(
        self,
        index: int,
        stroke: int,
        position: Any,
        *,
        joint: str | None = None,
        residual: float | None = None,
        detail: str = "",
    ) -> None:
        self.index = int(index)
        self.stroke = int(stroke)
        self.position = tuple(float(v) for v in position)
        self.joint = joint
        self.residual = residual
        pos = ", ".join(f"{v:.3f}" for v in self.position)
        msg = f"waypoint {self.index} (stroke {self.stroke}) at [{pos}] m is unreachable"
        if joint:
            msg += f": joint '{joint}' at its limit"
        if residual is not None:
            msg += f" (residual {residual:.2e})"
        if detail:
            msg += f"; {detail}"
        super().__init__(msg)


class TimingInfeasible(Infeasible):
    """A path segment cannot be timed within the limits.

    Attributes:
        segment: index of the segment (stroke or transition).
        status: the time-parameterization library's status or message.
    """

    def __init__(self, segment: int, status: str) -> None:
        self.segment = int(segment)
        self.status = str(status)
        super().__init__(f"segment {segment} cannot be timed: {status}")
