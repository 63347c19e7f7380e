"""``cleanplan reach``: the reach map of a surface, with the torso height and base poses.

:func:`run_reach` validates its inputs (raising :class:`~planner.errors.InvalidConfig`,
exit 2), loads the robot at the base pose, picks the torso height when asked
(``torso="auto"``: the candidate height with the largest reachable fraction on a coarse
map, see :data:`TORSO_FRACTIONS`), computes the map and, with ``plan_bases``, a set of
base poses covering the surface (:mod:`.bases`). :meth:`ReachResult.to_dict` is the JSON
of ``docs/reach.md``; wall-clock times are kept out of it (same inputs, same bytes).
"""

from __future__ import annotations

import dataclasses
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from extraction import Surface
from extraction.errors import ExtractionError
from extraction.numbers import finite_real
from extraction.plain import plain
from extraction.surface import load_surface, yaw_refusal

from ..errors import InvalidConfig
from ..robot import RobotModel, load_robot, robot_full_model
from ..robot.default_contact import default_contacts, require_no_default_contact
from ..tools import Tool, get_tool
from .collision import CollisionParams
from .footprint import require_base_clear_of_table
from .grid import REASONS, ReachMap, ReachParams, check_grid_size, reach_map

#: Format tag of the reach JSON.
REACH_FORMAT = "cleanplan.reach/1"
#: Where in its range ``torso="auto"`` tries the torso joint [-]: both ends and two points
#: between (the URDF range, narrowed to its soft limits when the robot honours them: on the
#: PR2's lift 0.0115, 0.1093, 0.2072, 0.305 m).
TORSO_FRACTIONS = (0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0)
#: The auto-torso maps use this many times the requested resolution (when the surface
#: allows): the choice needs the fraction, not the detail.
TORSO_COARSENING = 2.0
#: Decimals of lengths and angles in the JSON (0.1 um / 0.1 urad: below any tolerance).
JSON_DECIMALS = 7


@dataclass(frozen=True)
class ReachResult:
    """A reach map and how it was made.

    Attributes:
        map: the reach map at the chosen torso height and base pose.
        surface: the surface; tool: the tool; robot: the robot model used.
        params: the map settings.
        torso_fractions: reachable fraction per tried torso height [m -> -] (auto only).
        bases: the base plan (``plan_bases`` only), else ``None``.
        seconds: wall-clock time of :func:`run_reach` per stage [s]: ``total`` (robot
            loading, the torso choice, the map and the base planning), ``map`` (the map),
            ``torso`` (the auto-torso maps, ``torso="auto"`` only), ``bases`` (the base
            planning, ``plan_bases`` only). Not written to the JSON.
    """

    map: ReachMap
    surface: Surface
    tool: Tool
    robot: RobotModel
    params: ReachParams
    torso_fractions: dict[float, float]
    bases: Any = None
    seconds: dict[str, float] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """The reach JSON mapping (see ``docs/reach.md``)."""
        m = self.map
        r = JSON_DECIMALS
        points = []
        for k in range(len(m.points)):
            ok = bool(m.reason[k] == "reachable")
            points.append(
                {
                    "x": round(float(m.points[k, 0]), r),
                    "y": round(float(m.points[k, 1]), r),
                    "reachable": ok,
                    "reason": None if ok else str(m.reason[k]),
                    "margin": round(float(m.margin[k]), r) if ok else None,
                    "manipulability": round(float(m.manipulability[k]), r) if ok else None,
                    "yaw": round(float(m.yaw[k]), r) if ok and math.isfinite(m.yaw[k]) else None,
                }
            )
        counts = {reason: int(np.count_nonzero(m.reason == reason)) for reason in REASONS}
        out: dict[str, Any] = {
            "format": REACH_FORMAT,
            "parameters": {
                "robot": self.robot.file_reference("urdf"),
                "robot_name": self.robot.name,
                "tool": self.tool.name,
                "tool_class": self.tool.tool_class,
                "resolution": self.params.resolution,
                "base_pose": [round(float(v), r) for v in m.base_pose],
                "torso": round(m.torso, r),
                "torso_candidates": {
                    f"{h:.6g}": round(f, 6) for h, f in sorted(self.torso_fractions.items())
                },
                "position_margin": self.robot.position_margin,
                "table_thickness": CollisionParams.table_thickness,
                "collision_margin": self.params.ik.collision_margin,
                "self_collision_margin": self.params.ik.self_collision_margin,
                "check_collision": self.params.check_collision,
                "footprint": [float(v) for v in self.robot.footprint],
            },
            "surface": self.surface.to_dict(),
            "grid": {"nx": m.shape[1], "ny": m.shape[0], "dx": m.cell[0], "dy": m.cell[1]},
            "reachable_fraction": round(m.fraction, 6),
            "counts": counts,
            "points": points,
        }
        if self.bases is not None:
            out["bases"] = self.bases.to_dict()
        return out

    def summary(self) -> dict[str, Any]:
        """Short JSON-able summary for the terminal, with the wall-clock times: ``seconds``
        (the whole of :func:`run_reach`), ``map_seconds``, and ``torso_seconds`` (auto
        torso) and ``bases_seconds`` (base planning) when those ran [s]."""
        out: dict[str, Any] = {
            "reachable_fraction": round(self.map.fraction, 4),
            "points": len(self.map.points),
            "torso": self.map.torso,
            "seconds": round(self.seconds.get("total", self.map.seconds), 3),
            "map_seconds": round(self.seconds.get("map", self.map.seconds), 3),
        }
        if "torso" in self.seconds:
            out["torso_seconds"] = round(self.seconds["torso"], 3)
        if self.bases is not None:
            out["bases"] = len(self.bases.poses)
            out["lower_bound"] = self.bases.lower_bound
            out["bases_seconds"] = round(self.seconds.get("bases", self.bases.seconds), 3)
        return out


def _surface(surface: Surface | str | Path) -> Surface:
    if isinstance(surface, Surface):
        return surface
    if not isinstance(surface, str | os.PathLike):
        raise InvalidConfig(
            f"expected a Surface or a surface YAML path, got {type(surface).__name__} "
            "(a mapping: Surface.from_dict(...))",
            field="surface",
        )
    try:
        return load_surface(surface)
    except ExtractionError as exc:
        raise InvalidConfig(str(exc)) from None


def _base(base: Any) -> tuple[float, float, float] | None:
    if base is None:
        return None
    if isinstance(base, str):
        base = base.split(",")
    try:
        vals = tuple(float(v) for v in base)
    except (TypeError, ValueError):
        raise InvalidConfig(f"expected x,y,yaw numbers, got {plain(base)}", field="base") from None
    if len(vals) != 3 or not all(math.isfinite(v) for v in vals):
        raise InvalidConfig(
            f"expected three finite numbers x,y,yaw, got {plain(base)}", field="base"
        )
    refusal = yaw_refusal(vals[2])
    if refusal:
        raise InvalidConfig(f"yaw {refusal}", field="base")
    return vals


def run_reach(
    surface: Surface | str | Path,
    robot: str | Path | None = None,
    tool: str = "sponge",
    resolution: float = 0.02,
    base: Any = None,
    torso: float | str | None = None,
    plan_bases: bool = False,
    params: ReachParams | None = None,
) -> ReachResult:
    """The reach map of ``surface`` (see the module doc).

    Args:
        surface: a Surface or a surface YAML file.
        robot: robot YAML, ``None`` for the bundled PR2.
        tool: tool name from ``robots/tools.yaml``.
        resolution: grid spacing [m].
        base: [x, y, yaw] (m, m, rad) or ``"x,y,yaw"``; ``None`` keeps the robot file's.
        torso: held torso height [m], ``None`` (the robot file's) or ``"auto"``.
        plan_bases: also choose base poses covering the surface (:mod:`.bases`).
        params: map settings; its ``resolution`` is replaced by ``resolution``.

    Raises:
        InvalidConfig: a bad surface (zero size), a resolution larger than the surface, a
            base pose whose footprint overlaps the table, an unknown tool or a bad torso.
    """
    surf = _surface(surface)
    length = finite_real(resolution)
    if length is None or length <= 0.0:
        raise InvalidConfig(
            f"must be a positive length [m], got {resolution!r}", field="resolution"
        )
    resolution = length
    if params is not None and not isinstance(params, ReachParams):
        raise InvalidConfig(
            f"expected ReachParams or None, got {type(params).__name__}", field="params"
        )
    p = dataclasses.replace(params or ReachParams(), resolution=float(resolution))
    L, W = surf.size
    if resolution > min(L, W):
        raise InvalidConfig(
            f"resolution {resolution} m is larger than the surface ({L} x {W} m)",
            field="resolution",
        )
    check_grid_size(surf, p.resolution)  # before the robot is loaded
    start = time.perf_counter()
    seconds: dict[str, float] = {}
    the_tool = get_tool(tool)
    pose = _base(base)
    probe = load_robot(robot, base_pose=None if pose is None else list(pose))
    try:
        require_base_clear_of_table(probe.base_pose, probe.footprint, surf)
    except InvalidConfig as exc:
        if not plan_bases:
            raise
        # the map is drawn from this base; the base planning chooses its own poses
        raise InvalidConfig(
            f"{str(exc).split(': ', 1)[-1]}; the map is drawn from this base, the base "
            "planning then chooses its own: give the map a base pose off the table with "
            "--base x,y,yaw",
            field=exc.field,
        ) from None
    require_no_default_contact(probe)  # else a map of points no plan could be made for
    fractions: dict[float, float] = {}
    if torso == "auto":
        t0 = time.perf_counter()
        coarse = p.resolution * TORSO_COARSENING
        cp = dataclasses.replace(p, resolution=coarse if coarse <= min(L, W) else p.resolution)
        best = None
        for h in _torso_candidates(probe):
            rob = load_robot(robot, torso=h, base_pose=list(probe.base_pose))
            if default_contacts(rob):  # no plan starts there: plan refuses that height
                continue
            frac = reach_map(rob, the_tool, surf, cp).fraction
            fractions[h] = frac
            if best is None or frac > best[1]:
                best = (h, frac)
        if best is None:  # every height leaves links touching at rest: the first's error
            require_no_default_contact(
                load_robot(
                    robot, torso=_torso_candidates(probe)[0], base_pose=list(probe.base_pose)
                )
            )
        height: float | None = best[0]
        seconds["torso"] = time.perf_counter() - t0
    elif torso is None or isinstance(torso, int | float):
        height = None if torso is None else float(torso)
    else:
        try:
            height = float(torso)
        except (TypeError, ValueError):
            raise InvalidConfig(
                f"expected a height [m] or 'auto', got {torso!r}", field="torso"
            ) from None
    rob = load_robot(robot, torso=height, base_pose=list(probe.base_pose))
    require_no_default_contact(rob)  # at the height mapped, as plan refuses it
    rmap = reach_map(rob, the_tool, surf, p)
    seconds["map"] = rmap.seconds
    plan = None
    if plan_bases:
        from .bases import BaseParams
        from .bases import plan_bases as _plan

        t0 = time.perf_counter()
        held = None if rob.torso_joint is None else rob.torso  # a robot with no torso: none
        plan = _plan(surf, the_tool, robot=robot, torso=held, params=BaseParams(reach=p))
        seconds["bases"] = time.perf_counter() - t0
    seconds["total"] = time.perf_counter() - start
    return ReachResult(rmap, surf, the_tool, rob, p, fractions, plan, seconds)


def _torso_candidates(robot: RobotModel) -> tuple[float, ...]:
    """:data:`TORSO_FRACTIONS` of the range of the robot's ``torso_joint`` (its URDF range,
    narrowed to the soft limits the robot honours).

    Raises:
        InvalidConfig: the robot names no torso joint.
    """
    if robot.torso_joint is None:
        raise InvalidConfig(
            f"robot '{robot.name}' names no torso_joint, so 'auto' has nothing to choose",
            source=robot.source,
            field="torso",
        )
    full = robot_full_model(robot)
    jm = full.joints[full.getJointId(robot.torso_joint)]
    lo, hi = full.lowerPositionLimit[jm.idx_q], full.upperPositionLimit[jm.idx_q]
    if robot.torso_joint in robot.soft_limits:  # a held value must lie inside them too
        soft_lo, soft_hi = robot.soft_limits[robot.torso_joint]
        lo, hi = max(lo, soft_lo), min(hi, soft_hi)
    # on a 1 µm grid inside the range: the ends rounded inward, so that the heights, as
    # the reach JSON writes them, are ones the robot accepts
    lo, hi = math.ceil(float(lo) * 1e6 - 1e-6) / 1e6, math.floor(float(hi) * 1e6 + 1e-6) / 1e6
    return tuple(min(max(round(lo + f * (hi - lo), 6), lo), hi) for f in TORSO_FRACTIONS)
