"""Reachability on large surfaces: reach maps, table collision, base placement.

Modules: :mod:`.solver` (point IK), :mod:`.bounds` (proved reach bound), :mod:`.scene` (the
map's collision test: the planner's collision scene at its margins), :mod:`.collision` (the
table box; arm meshes vs table and body, coal),
:mod:`.grid` (the reach map), :mod:`.footprint` (base and table footprints),
:mod:`.basemap` (one reach map in the base frame, looked up per candidate),
:mod:`.cover` (greedy and exact set cover), :mod:`.bases` (base placement),
:mod:`.patches`, :mod:`.multi` (multi-base plans), :mod:`.run` (``cleanplan reach``),
:mod:`.figure` (matplotlib, the only one).
"""

from .bases import BaseParams, BasePlan, plan_bases
from .collision import CollisionChecker, CollisionParams
from .grid import REASONS, ReachMap, ReachParams, reach_map
from .run import ReachResult, run_reach
from .solver import PointParams, PointSolver

__all__ = [
    "REASONS",
    "BaseParams",
    "BasePlan",
    "CollisionChecker",
    "CollisionParams",
    "PointParams",
    "PointSolver",
    "ReachMap",
    "ReachParams",
    "ReachResult",
    "plan_bases",
    "reach_map",
    "run_reach",
]
