"""Cleaning pattern -> surface path -> executable joint trajectory (PR2 by default)."""

from typing import Any

from .errors import (
    CollisionUnavoidable,
    ContactNotHeld,
    ContactOutside,
    ContactSampleError,
    ContactTilted,
    CoverageShort,
    Infeasible,
    InvalidConfig,
    PlanningError,
    PositionLimitExceeded,
    TimingInfeasible,
    UnreachableWaypoint,
)

__all__ = [
    "CollisionUnavoidable",
    "ContactNotHeld",
    "ContactOutside",
    "ContactSampleError",
    "ContactTilted",
    "CoverageShort",
    "Infeasible",
    "InvalidConfig",
    "PlanningError",
    "PositionLimitExceeded",
    "SurfacePath",
    "TimingInfeasible",
    "UnreachableWaypoint",
    "load_path",
    "save_path",
]


def __getattr__(name: str) -> Any:
    """``SurfacePath``, ``load_path`` and ``save_path`` from :mod:`.path`, imported when
    first asked for: importing the package stays light (the ``cleanplan`` console script
    starts from :mod:`.console`, which must be able to catch a Ctrl-C during the imports)."""
    if name in ("SurfacePath", "load_path", "save_path"):
        from . import path

        return getattr(path, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
