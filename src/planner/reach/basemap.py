"""One reach map in the robot's base frame, looked up for many candidate base poses.

For a horizontal surface at height ``h`` the reachable set relative to the base does not
depend on where the base stands, except through the table (which the arm must not
touch). :func:`base_frame_map` computes one reach map (:func:`~planner.reach.grid.reach_map`,
full point IK and collision) of a horizontal rectangle at height ``h`` in the base frame,
from the base footprint's front edge plus ``clearance`` out to the arm's wrist sphere, with
the table box under that whole rectangle: the real table in front of a candidate lies
inside it (for a candidate facing its edge), so the lookup is conservative for collision.

:meth:`BaseFrameMap.lookup` transforms points into a candidate's base frame and counts a
point reachable when its nearest map cell centre is (or, with ``corners``, when the four
centres around it all are; the margin is their smallest). Candidates turned from the edge see some table points outside the
rectangle (beside the footprint): those count as unreachable. The planner verifies the
chosen poses with their own maps at the end (:func:`~planner.reach.bases.plan_bases`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from extraction import Surface

from ..robot import RobotModel
from ..tools import Tool
from .grid import ReachParams, reach_map, sampled_reach
from .solver import PointSolver

#: Largest angle of a surface's normal from the vertical for which the base-frame map is
#: used [rad]; a tilted surface's reach depends on the base pose beyond a planar move.
HORIZONTAL_TOLERANCE = 1.0e-6


@dataclass(frozen=True)
class BaseFrameMap:
    """A reach map of a horizontal rectangle in the base frame.

    Attributes:
        origin: base-frame (x, y) of cell centre (0, 0), shape (2,) [m].
        cell: (dx, dy) cell size [m].
        reachable: shape (ny, nx) bool; margin: shape (ny, nx) [rad] (NaN: unreachable).
        height: the rectangle's height above the floor [m]; torso: held torso [m].
        seconds: wall-clock time of the map [s].
        corners: look up the four cell centres around a point (all must be reachable)
            instead of the nearest one (see :data:`BaseParams.cache_corners`).
    """

    origin: np.ndarray
    cell: tuple[float, float]
    reachable: np.ndarray
    margin: np.ndarray
    height: float
    torso: float
    seconds: float
    corners: bool = False

    def lookup(self, points: np.ndarray, base_pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(reachable, shape (N,); margin, shape (N,) [rad], 0 where unreachable) of world
        points (x, y), shape (N, 2) [m], from a base at ``base_pose`` [x, y, yaw]."""
        x, y, yaw = (float(v) for v in base_pose)
        c, s = math.cos(yaw), math.sin(yaw)
        d = np.asarray(points, dtype=float)[:, :2] - np.array([x, y])
        local = np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]])
        f = (local - self.origin) / np.array(self.cell)
        ny, nx = self.reachable.shape
        m0 = np.nan_to_num(self.margin, nan=0.0)
        if self.corners:
            i0 = np.floor(f).astype(int)
            inside = (i0[:, 0] >= 0) & (i0[:, 0] < nx - 1) & (i0[:, 1] >= 0) & (i0[:, 1] < ny - 1)
            ix, iy = np.clip(i0[:, 0], 0, nx - 2), np.clip(i0[:, 1], 0, ny - 2)
            steps = ((0, 0), (0, 1), (1, 0), (1, 1))
        else:
            i0 = np.rint(f).astype(int)
            inside = (i0[:, 0] >= 0) & (i0[:, 0] < nx) & (i0[:, 1] >= 0) & (i0[:, 1] < ny)
            ix, iy = np.clip(i0[:, 0], 0, nx - 1), np.clip(i0[:, 1], 0, ny - 1)
            steps = ((0, 0),)
        ok = inside.copy()
        marg = np.full(len(local), np.inf)
        for dy, dx in steps:
            ok &= self.reachable[iy + dy, ix + dx]
            marg = np.minimum(marg, m0[iy + dy, ix + dx])
        return ok, np.where(ok, marg, 0.0)


def horizontal(surface: Surface) -> bool:
    """True when the surface's normal is the world z axis (within the tolerance)."""
    n = np.asarray(surface.normal, dtype=float)
    return math.acos(max(-1.0, min(1.0, float(n[2]) / float(np.linalg.norm(n))))) <= (
        HORIZONTAL_TOLERANCE
    )


def base_frame_map(
    robot: RobotModel,
    tool: Tool,
    height: float,
    clearance: float,
    params: ReachParams,
    corners: bool = True,
) -> BaseFrameMap:
    """The base-frame reach map at ``height`` [m] (see the module doc).

    Args:
        robot: the robot at base pose [0, 0, 0] (its torso is held).
        tool: the tool; clearance: the footprint's distance from the table [m].
        params: map settings (their resolution is the map's cell).
        corners: the lookup's mode (:attr:`BaseFrameMap.corners`).
    """
    t0 = time.perf_counter()
    solver = PointSolver(robot, tool.offset, params.point)
    sphere = sampled_reach(robot, tool.offset, params.point, params.reach_samples)
    wrist = solver.wrist_offset()
    x0 = 0.5 * float(robot.footprint[0]) + clearance
    if sphere is not None and wrist is not None:
        shoulder, radius = sphere
        reach = radius + params.reach_margin + float(np.linalg.norm(wrist))
        x1 = float(shoulder[0]) + reach
        y0, y1 = float(shoulder[1]) - reach, float(shoulder[1]) + reach
    else:
        x1, y0, y1 = x0 + 1.5, -1.5, 1.5
    L = max(x1 - x0, 2.0 * params.resolution)
    W = y1 - y0
    rect = Surface((L, W), (x0, y0, height))
    m = reach_map(robot, tool, rect, params)
    ny, nx = m.shape
    return BaseFrameMap(
        origin=np.array([x0 + 0.5 * m.cell[0], y0 + 0.5 * m.cell[1]]),
        cell=m.cell,
        reachable=m.reachable.reshape(ny, nx),
        margin=m.margin.reshape(ny, nx),
        height=float(height),
        torso=float(robot.torso),
        seconds=time.perf_counter() - t0,
        corners=corners,
    )
