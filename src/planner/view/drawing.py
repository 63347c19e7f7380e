"""The still parts of a plan's scene in viser: table, surface heat map, normal, paths, bases.

Colours: the executed contact path by tool speed (matplotlib's ``viridis``: dark slow,
yellow fast), the planned path blue, the heat map (strokes that wiped a cell) ``YlOrRd``
over the bare surface's light grey. Every node sits under ``/plan``.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..checks.contact import surface_rotation
from ..checks.plan_file import PlanData
from .robot_meshes import wxyz
from .scene import PlanScene, surface_corners

#: Colour of the bare surface and of the table (RGB 0-255).
SURFACE_GREY = (225, 225, 225)
TABLE_BROWN = (150, 120, 90)
PLANNED_BLUE = (40, 90, 220)


def colormap(values: np.ndarray, name: str, vmax: float) -> np.ndarray:
    """RGB colours (0-255) of ``values`` in [0, vmax], shape (N, 3), uint8."""
    from matplotlib import colormaps

    scaled = np.clip(np.nan_to_num(values) / max(vmax, 1e-12), 0.0, 1.0)
    return (colormaps[name](scaled)[:, :3] * 255).round().astype(np.uint8)


def draw_table(server, plan: PlanData, depth: float, name: str = "/plan/table") -> None:
    """The table: a box whose top face is the surface rectangle, ``depth`` [m] deep."""
    rotation = surface_rotation(plan)
    length, width = (float(v) for v in plan.surface_size)
    centre = plan.surface_origin + rotation @ np.array([0.5 * length, 0.5 * width, -0.5 * depth])
    server.scene.add_box(
        name,
        color=TABLE_BROWN,
        dimensions=(length, width, depth * 0.98),
        position=tuple(centre),
        wxyz=wxyz(rotation),
    )
    # Four legs from the corners of the box's bottom face down to the floor (z = 0).
    for k, corner in enumerate(surface_corners(plan)):
        inward = centre[:2] - corner[:2]
        foot = corner - depth * rotation[:, 2]
        foot[:2] += 0.03 * inward / max(float(np.linalg.norm(inward)), 1e-9)
        if foot[2] > 0.0:
            server.scene.add_box(
                f"{name}_legs/{k}",
                color=TABLE_BROWN,
                dimensions=(0.03, 0.03, float(foot[2])),
                position=(float(foot[0]), float(foot[1]), 0.5 * float(foot[2])),
            )


def draw_surface(server, plan: PlanData, heat: np.ndarray | None, lift: float) -> None:
    """The surface rectangle coloured by ``heat`` (strokes per cell, shape (nx, ny)), its
    outline and its outward normal (an arrow 10 cm long from its centre)."""
    rotation = surface_rotation(plan)
    length, width = (float(v) for v in plan.surface_size)
    normal = rotation[:, 2]
    centre = plan.surface_origin + rotation @ np.array([0.5 * length, 0.5 * width, 0.0])
    if heat is None:
        heat = np.zeros((1, 1), dtype=np.int32)
    colours = np.tile(np.array(SURFACE_GREY, dtype=np.uint8), (heat.size, 1))
    wiped = heat.ravel() > 0
    if np.any(wiped):
        top = float(max(heat.max(), 2))
        colours[wiped] = colormap(0.25 + 0.75 * heat.ravel()[wiped] / top, "YlOrRd", 1.0)
    # Image rows run from the far edge (y = W) to y = 0, columns along x.
    image = colours.reshape(heat.shape[0], heat.shape[1], 3).transpose(1, 0, 2)[::-1]
    server.scene.add_image(
        "/plan/surface",
        np.ascontiguousarray(image),
        render_width=length,
        render_height=width,
        format="png",
        position=tuple(centre + 0.5 * lift * normal),
        wxyz=wxyz(rotation),
    )
    corners = surface_corners(plan) + lift * normal
    outline = np.stack([corners, np.roll(corners, -1, axis=0)], axis=1)
    server.scene.add_line_segments("/plan/outline", outline, (60, 60, 60), thickness=0.003)
    arrow = np.array([[centre, centre + 0.10 * normal]])
    server.scene.add_line_segments("/plan/normal", arrow, (20, 160, 20), thickness=0.006)


def draw_paths(server, scene: PlanScene) -> float:
    """The executed contact path (by FK, coloured by speed) and the planned one; returns
    the top of the speed scale [m/s]."""
    lift = scene.params.path_lift * scene.surface.surface_normal
    vmax = max(float(np.max(seg.speed)) for seg in scene.segments)
    for k, seg in enumerate(scene.segments):
        points = seg.executed + lift
        ok = np.all(np.isfinite(points[:-1]), axis=1) & np.all(np.isfinite(points[1:]), axis=1)
        pairs = np.stack([points[:-1], points[1:]], axis=1)[ok]
        speed = 0.5 * (seg.speed[:-1] + seg.speed[1:])[ok]
        colours = colormap(speed, "viridis", vmax)
        server.scene.add_line_segments(
            f"/plan/executed/{k}",
            pairs,
            np.stack([colours, colours], axis=1),
            thickness=0.004,
        )
    if scene.planned is not None:
        position, contact = scene.planned
        on = contact[:-1] & contact[1:]
        pairs = np.stack([position[:-1], position[1:]], axis=1)[on] + 2 * lift
        server.scene.add_line_segments("/plan/planned", pairs, PLANNED_BLUE, thickness=0.0015)
    return vmax


def draw_bases(server, scene: PlanScene) -> None:
    """A frame (axes) at every segment's base pose, labelled when there are several."""
    for k, seg in enumerate(scene.segments):
        x, y, yaw = (float(v) for v in seg.plan.base_pose)
        rotation = pin.utils.rpyToMatrix(0.0, 0.0, yaw)
        server.scene.add_frame(
            f"/plan/bases/{k}",
            axes_length=0.25,
            axes_radius=0.01,
            position=(x, y, 0.0),
            wxyz=wxyz(rotation),
        )
        if len(scene.segments) > 1:
            server.scene.add_label(f"/plan/bases/{k}/label", f"base {k}", position=(0.0, 0.0, 0.05))


def draw_plan(server, scene: PlanScene) -> float:
    """Every still part of a plan's scene; returns the top of the speed scale [m/s]."""
    plan = scene.surface
    draw_table(server, plan, scene.params.table_depth)
    draw_surface(server, plan, scene.heat, scene.params.path_lift)
    draw_bases(server, scene)
    return draw_paths(server, scene)
