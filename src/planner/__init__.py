"""Cleaning pattern -> surface path -> executable PR2 joint trajectory."""

from .errors import Infeasible, InvalidConfig, PlanningError, TimingInfeasible, UnreachableWaypoint
from .path import SurfacePath, load_path, save_path

__all__ = [
    "Infeasible",
    "InvalidConfig",
    "PlanningError",
    "SurfacePath",
    "TimingInfeasible",
    "UnreachableWaypoint",
    "load_path",
    "save_path",
]
