"""Base placement: a few base poses [x, y, yaw] from which the arm reaches the whole surface.

Candidates stand along the table's free edges, facing the table (robot x axis along the
edge's inward normal, and turned by each of ``yaw_offsets``), their square footprint
``clearance`` outside the table's, at ``spacing`` steps along each edge and ``standoffs``
further back; in front of a wall's face, facing it (:data:`WALL_ANGLE`).

Evaluation: for a horizontal surface, one reach map in the base frame
(:mod:`.basemap`, ``cache_resolution``) is computed once and every candidate's coverage
of the planning grid (``resolution``) is a lookup of the grid transformed into its base
frame; otherwise (a tilted surface) each candidate gets its own reach map, computed by
moving the *surface* into the robot's frame (one robot model).

Selection (:mod:`.cover`), on the masks eroded by ``erosion`` cells: greedy set cover,
then an exact branch-and-bound search for covers with fewer poses, down to the lower
bound ``ceil(coverable points / best single pose's points)``; ties to the most margin. Verification: every chosen pose whose row came
from the lookup gets its own full map (point IK + collision with the real table); its
row is replaced and the cover is chosen again, until every chosen pose is verified
(``verify_rounds``; after them, only verified poses may be chosen). Points the chosen,
verified poses do not reach are reported in ``uncovered``, never dropped.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from extraction import Surface

from ..errors import InvalidConfig
from ..robot import load_robot
from ..tools import Tool
from .basemap import base_frame_map, horizontal
from .cover import CoverParams, cover
from .footprint import base_clear_of_table
from .grid import ReachContext, ReachParams, reach_map, surface_grid
from .patches import eroded
from .solver import PointParams

#: The table's edges in the surface frame, as (name, point on the edge (x, y) as
#: fractions of (L, W), direction along the edge, inward normal).
EDGES = {
    "y_min": ((0.0, 0.0), (1.0, 0.0), (0.0, 1.0)),
    "x_max": ((1.0, 0.0), (0.0, 1.0), (-1.0, 0.0)),
    "y_max": ((1.0, 1.0), (-1.0, 0.0), (0.0, -1.0)),
    "x_min": ((0.0, 1.0), (0.0, -1.0), (1.0, 0.0)),
}


#: Cold starts per point of the planning maps (the single-map default is 6): many
#: candidates are evaluated, and a point one candidate misses is usually another's.
PLANNING_COLD_STARTS = 2


@dataclass(frozen=True)
class BaseParams:
    """Settings of the base planner.

    Attributes:
        resolution: grid spacing of the planning maps [m]. 4 cm: half the sponge's depth,
            fine enough that a covered grid leaves no tool-sized hole, 4x fewer points
            than a 2 cm map.
        clearance: the base footprint stays this far outside the table's [m]. 3 cm: room
            for base localisation error without giving up the arm's reach.
        spacing: candidate spacing along an edge [m].
        standoffs: extra distances back from the closest pose [m].
        overhang: candidates extend this far past each corner along the edge [m]; the arm
            is on the robot's right, so the best pose for a corner is past it.
        free_edges: edges of the surface the robot may stand at (names of :data:`EDGES`).
        yaw_offsets: turns of each candidate from facing the edge [rad]. 0, +-0.3: a base
            turned a little reaches further along the edge with its right arm.
        cache_resolution: cell of the base-frame map [m]. 2 cm: half the planning grid,
            so the four-corner lookup loses at most a cell at the edge of reach.
        cache_corners: a grid point counts as reached in the lookup only when the four
            map cells around it are. True: conservative; the nearest-cell lookup (False)
            adds a band at the edge of reach that costs more poses than it covers
            (1.2 x 0.8 m: 6 poses for 100 % instead of 4 for 99.3 %; docs/reach.md).
        erosion: the cover works on each pose's mask eroded by this many planning cells
            [-] (:func:`~planner.reach.patches.eroded`), so that neighbouring poses
            overlap: the path-following IK reaches a little less far than the point IK,
            and a multi-base plan cuts strokes there (:mod:`.multi`). 1: one 4 cm cell.
        cover: the cover search.
        verify_rounds: largest number of verify-and-choose-again rounds.
        reach: the map settings (its resolution is replaced by ``resolution``; fewer
            cold starts than a single map, :data:`PLANNING_COLD_STARTS`).
    """

    resolution: float = 0.04
    clearance: float = 0.03
    spacing: float = 0.1
    standoffs: tuple[float, ...] = (0.0,)
    overhang: float = 0.4
    free_edges: tuple[str, ...] = tuple(EDGES)
    yaw_offsets: tuple[float, ...] = (0.0, 0.3, -0.3)
    cache_resolution: float = 0.02
    cache_corners: bool = True
    erosion: int = 1
    cover: CoverParams = field(default_factory=CoverParams)
    verify_rounds: int = 6
    reach: ReachParams = field(
        default_factory=lambda: ReachParams(point=PointParams(cold_starts=PLANNING_COLD_STARTS))
    )

    def __post_init__(self) -> None:
        for name in ("resolution", "spacing", "cache_resolution"):
            if not getattr(self, name) > 0.0:
                raise InvalidConfig("must be positive [m]", field=name)
        if self.clearance < 0.0 or self.overhang < 0.0 or min(self.standoffs, default=0.0) < 0.0:
            raise InvalidConfig("clearance, overhang and standoffs must be >= 0 [m]")
        unknown = set(self.free_edges) - set(EDGES)
        if not self.yaw_offsets or self.verify_rounds < 1:
            raise InvalidConfig("yaw_offsets must be non-empty and verify_rounds >= 1")
        if unknown or not self.free_edges:
            raise InvalidConfig(
                f"free_edges must be a non-empty subset of {list(EDGES)}, got {self.free_edges}",
                field="free_edges",
            )


@dataclass(frozen=True)
class BasePlan:
    """Chosen base poses and what each covers.

    Attributes:
        poses: chosen base poses [x, y, yaw] in the world, shape (B, 3) (m, m, rad).
        torso: torso height the maps used [m].
        points: planning-grid points in the surface frame, shape (N, 2) [m].
        assignment: index into ``poses`` of the pose that covers each point (most margin),
            -1 where no candidate reaches it, shape (N,).
        reach: per chosen pose, its reachable mask over the points, shape (B, N).
        margin: per chosen pose and point, joint-limit margin [rad] (NaN: unreachable).
        uncovered: surface-frame points no candidate reaches, shape (U, 2) [m].
        lower_bound: ceil(coverable points / best single pose's points) over the
            candidates' rows (looked up or verified).
        candidates: number of candidate poses evaluated; resolution: planning grid [m];
        verified: number of full maps computed; seconds: wall-clock time [s].
    """

    poses: np.ndarray
    torso: float
    points: np.ndarray
    assignment: np.ndarray
    reach: np.ndarray
    margin: np.ndarray
    uncovered: np.ndarray
    lower_bound: int
    candidates: int
    resolution: float
    seconds: float
    verified: int = 0

    @property
    def covered_fraction(self) -> float:
        """Fraction of the planning grid covered by the chosen poses [-]."""
        return float(np.mean(self.assignment >= 0))

    def to_dict(self) -> dict[str, Any]:
        """JSON-able (no wall-clock time)."""
        return {
            "poses": [[round(float(v), 7) for v in p] for p in self.poses],
            "torso": self.torso,
            "resolution": self.resolution,
            "covered_fraction": round(self.covered_fraction, 6),
            "lower_bound": self.lower_bound,
            "candidates": self.candidates,
            "assignment": [int(a) for a in self.assignment],
            "uncovered": [[round(float(v), 7) for v in p] for p in self.uncovered],
        }


def surface_in_base(surface: Surface, base_pose: np.ndarray) -> Surface:
    """The surface expressed in the frame of a base at ``base_pose`` [x, y, yaw]."""
    x, y, yaw = (float(v) for v in base_pose)
    c, s = math.cos(yaw), math.sin(yaw)
    rot_t = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
    origin = rot_t @ (np.asarray(surface.origin) - np.array([x, y, 0.0]))
    normal = rot_t @ np.asarray(surface.normal)
    return Surface(surface.size, tuple(origin), surface.yaw - yaw, tuple(normal))


#: A surface whose normal is farther than this from the world z axis is a wall for the
#: candidates [rad]: the robot stands in front of its face (:func:`_wall_candidates`),
#: not at the edges of its rectangle, which on a wall are its ends and its top and
#: bottom (a review found the chosen poses past a 1.5 m wall's end, facing along it).
WALL_ANGLE = math.radians(45.0)


def candidates(surface: Surface, params: BaseParams, footprint: np.ndarray) -> np.ndarray:
    """Candidate base poses [x, y, yaw] in the world, shape (C, 3) (m, m, rad), for a base
    of ``footprint`` [length, width] [m] facing the table (or a wall's face,
    :data:`WALL_ANGLE`)."""
    normal = np.asarray(surface.normal, dtype=float)
    if math.acos(max(-1.0, min(1.0, float(normal[2])))) > WALL_ANGLE:
        return _wall_candidates(surface, params, footprint)
    L, W = surface.size
    rot = np.asarray(surface.rotation)
    out = []
    for name in params.free_edges:
        corner, along, inward = (np.asarray(v) for v in EDGES[name])
        length = L if along[0] else W
        start = corner * np.array([L, W])
        steps = _edge_steps(length, params)
        for back in params.standoffs:
            dist = 0.5 * float(footprint[0]) + params.clearance + back
            for t in steps:
                local = start + along * t - inward * dist
                world = surface.to_world(np.array([[local[0], local[1], 0.0]]))[0]
                facing = rot[:2, :2] @ inward
                yaw = math.atan2(facing[1], facing[0])
                for turn in params.yaw_offsets:
                    pose = np.array([world[0], world[1], yaw + turn])
                    if base_clear_of_table(pose, footprint, surface, params.clearance - 1e-9):
                        out.append(pose)
    return np.array(out).reshape(-1, 3)


def _edge_steps(length: float, params: BaseParams) -> np.ndarray:
    """Positions [m] along an edge of ``length`` [m], from its start: every ``spacing``
    from ``overhang`` before it to ``overhang`` past it, centred on the edge."""
    count = int(math.floor((length + 2 * params.overhang) / params.spacing + 1e-9)) + 1
    steps = -params.overhang + params.spacing * np.arange(count)
    return steps + 0.5 * (length + 2 * params.overhang - params.spacing * (count - 1))


def _wall_candidates(surface: Surface, params: BaseParams, footprint: np.ndarray) -> np.ndarray:
    """Candidates in front of a wall's face: along its horizontal extent (its own edges'
    ``spacing``, ``overhang`` and ``standoffs``), ``clearance`` in front of it, facing it
    (and turned by ``yaw_offsets``); ``free_edges`` does not apply (a wall has one free
    side)."""
    normal = np.asarray(surface.normal, dtype=float)
    out_h = normal[:2] / float(np.linalg.norm(normal[:2]))  # the floor's way out of the face
    yaw = math.atan2(-out_h[1], -out_h[0])
    rot = np.asarray(surface.rotation)
    along = rot[:2, 0] / max(float(np.linalg.norm(rot[:2, 0])), 1e-12)
    corners = surface.to_world(
        np.array([[0.0, 0.0, 0.0], [surface.size[0], 0.0, 0.0], [0.0, surface.size[1], 0.0]])
    )
    # the face's horizontal extent and its foot, on the floor plane
    ends = [float(c[:2] @ along) for c in corners]
    lo, hi = min(ends), max(ends)
    front = max(float(c[:2] @ out_h) for c in corners)  # the face's farthest point out
    steps = lo + _edge_steps(hi - lo, params)
    out = []
    for back in params.standoffs:
        dist = 0.5 * float(footprint[0]) + params.clearance + back
        for t in steps:
            xy = along * t + out_h * (front + dist)
            for turn in params.yaw_offsets:
                pose = np.array([xy[0], xy[1], yaw + turn])
                if base_clear_of_table(pose, footprint, surface, params.clearance - 1e-9):
                    out.append(pose)
    return np.array(out).reshape(-1, 3)


def plan_bases(
    surface: Surface,
    tool: Tool,
    *,
    robot: Any = None,
    torso: float | None = None,
    params: BaseParams = BaseParams(),
) -> BasePlan:
    """Fewest base poses covering ``surface``, then most margin (see the module doc)."""
    import dataclasses

    t0 = time.perf_counter()
    rp = dataclasses.replace(params.reach, resolution=params.resolution)
    shape, _, pts = surface_grid(surface, params.resolution)
    world = surface.to_world(np.column_stack([pts, np.zeros(len(pts))]))
    rob = load_robot(robot, torso=torso, base_pose=[0.0, 0.0, 0.0])
    cands = candidates(surface, params, rob.footprint)
    reach = np.zeros((len(cands), len(pts)), dtype=bool)
    margin = np.zeros((len(cands), len(pts)))
    ctx: list[ReachContext] = []

    def full_map(c: int) -> None:
        moved = surface_in_base(surface, cands[c])
        if not ctx:
            ctx.append(ReachContext(rob, tool, rp, moved))
        m = reach_map(rob, tool, moved, rp, ctx[0])
        reach[c] = m.reachable
        margin[c] = np.nan_to_num(m.margin, nan=0.0)

    verified: set[int] = set()
    if horizontal(surface) and len(cands):
        cp = dataclasses.replace(params.reach, resolution=params.cache_resolution)
        height = float(world[0, 2])
        cache = base_frame_map(rob, tool, height, params.clearance, cp, params.cache_corners)
        for c, pose in enumerate(cands):
            reach[c], margin[c] = cache.lookup(world[:, :2], pose)
    else:
        for c in range(len(cands)):
            full_map(c)
        verified = set(range(len(cands)))

    def robust() -> np.ndarray:
        return np.array([eroded(r, shape, params.erosion) for r in reach]).reshape(reach.shape)

    chosen = cover(robust(), margin, params.cover)
    for last in range(params.verify_rounds + 1):
        todo = [c for c in chosen if c not in verified]
        if not todo:
            break
        if last == params.verify_rounds:
            # out of rounds: only verified poses may be chosen
            reach[[c for c in range(len(cands)) if c not in verified]] = False
            chosen = cover(robust(), margin, params.cover)
            break
        for c in todo:
            full_map(c)
            verified.add(c)
        chosen = cover(robust(), margin, params.cover)
    any_reach = reach.any(axis=0)
    best_single = int(reach.sum(axis=1).max()) if len(cands) else 0
    coverable = int(any_reach.sum())
    lower = int(math.ceil(coverable / best_single)) if best_single else 0
    sub_r = reach[chosen]
    sub_m = np.where(sub_r, margin[chosen], np.nan)
    covered = sub_r.any(axis=0)
    scored = np.where(sub_r, np.nan_to_num(sub_m, nan=-1.0), -np.inf)
    assign = np.where(covered, np.argmax(scored, axis=0), -1) if chosen else np.full(len(pts), -1)
    return BasePlan(
        poses=cands[chosen].reshape(-1, 3),
        torso=float(rob.torso),
        points=pts,
        assignment=assign,
        reach=sub_r,
        margin=sub_m,
        uncovered=pts[~covered] if chosen else pts,
        lower_bound=lower,
        candidates=len(cands),
        resolution=params.resolution,
        seconds=time.perf_counter() - t0,
        verified=len(verified),
    )
