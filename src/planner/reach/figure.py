"""Figure of a reach map (the one module of :mod:`planner.reach` that uses matplotlib).

Top view in the world: the surface's grid points coloured by manipulability where
reachable and by reason where not, the table outline, the robot's square footprint to
scale at its base pose (black, dashed) with an arrow along its x axis; with a base plan,
the planning points coloured by the pose that covers them and every chosen footprint (in
the pose's colour, solid).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .footprint import base_corners, table_corners
from .run import ReachResult

#: Colours of the unreachable reasons.
REASON_COLOURS = {"out_of_reach": "0.85", "joint_limit": "tab:orange", "collision": "tab:red"}
#: Figure size [in] and resolution [dpi].
FIGSIZE = (7.0, 6.0)
DPI = 120


#: Colour and line style of the footprint at the map's base pose: black dashed, apart
#: from the chosen bases' tab10 colours (its blue was base 0's) and the table's solid black.
MAP_BASE_STYLE = ("k", "--")


def _footprint(
    ax,
    pose: np.ndarray,
    footprint: np.ndarray,
    colour: str,
    label: str | None,
    linestyle: str = "-",
) -> None:
    corners = base_corners(pose, footprint)
    ring = np.vstack([corners, corners[:1]])
    ax.plot(ring[:, 0], ring[:, 1], color=colour, lw=1.5, ls=linestyle, label=label)
    x, y, yaw = pose
    ax.arrow(x, y, 0.25 * math.cos(yaw), 0.25 * math.sin(yaw), width=0.01, color=colour)


def _cell_marker_size(result: ReachResult, m) -> float:
    """Scatter marker area [pt^2] of one grid cell: the cell's width in points on the axes
    (equal aspect, its x span the table's and the base footprints', about 55 % of the
    figure's width beside the colour bar), so that the map's squares tile the table."""
    corners = [table_corners(result.surface)]
    poses = [m.base_pose] + ([] if result.bases is None else list(result.bases.poses))
    corners += [base_corners(np.asarray(p), result.robot.footprint) for p in poses]
    xs = np.concatenate([c[:, 0] for c in corners])
    ys = np.concatenate([c[:, 1] for c in corners])
    width_in, height_in = 0.55 * FIGSIZE[0], 0.8 * FIGSIZE[1]
    inches_per_m = min(width_in / max(np.ptp(xs), 1e-3), height_in / max(np.ptp(ys), 1e-3))
    cell_pt = float(min(m.cell)) * inches_per_m * 72.0
    return max(2.0, 0.8 * cell_pt * cell_pt)


def figure_reach(result: ReachResult, out_png: str | Path) -> None:
    """Write the reach figure of ``result`` to ``out_png``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    m = result.map
    fig, ax = plt.subplots(figsize=FIGSIZE)
    table = np.vstack([table_corners(result.surface), table_corners(result.surface)[:1]])
    ax.plot(table[:, 0], table[:, 1], color="k", lw=1.0, label="table")
    size = _cell_marker_size(result, m)
    for reason, colour in REASON_COLOURS.items():
        sel = m.reason == reason
        if sel.any():
            ax.scatter(
                m.world[sel, 0],
                m.world[sel, 1],
                s=size,
                c=colour,
                marker="s",
                label=f"{reason.replace('_', ' ')} ({int(sel.sum())})",
                linewidths=0,
            )
    ok = m.reachable
    if ok.any():
        sc = ax.scatter(
            m.world[ok, 0],
            m.world[ok, 1],
            s=size,
            c=m.manipulability[ok],
            cmap="viridis",
            marker="s",
            linewidths=0,
            label=f"reachable from the map's base ({100 * m.fraction:.1f} %)",
        )
        fig.colorbar(sc, ax=ax, label="manipulability sqrt(det(J J'))")
    size_m = result.robot.footprint
    colour, style = MAP_BASE_STYLE
    _footprint(
        ax,
        m.base_pose,
        size_m,
        colour,
        f"map's base footprint ({size_m[0]:.2f} x {size_m[1]:.2f} m)",
        linestyle=style,
    )
    if result.bases is not None:
        plan = result.bases
        cmap = plt.get_cmap("tab10")
        world = result.surface.to_world(np.column_stack([plan.points, np.zeros(len(plan.points))]))
        n = len(plan.points)
        for b, pose in enumerate(plan.poses):
            sel = plan.assignment == b
            # each chosen base's points: hollow rings of its colour over the map's squares
            ax.scatter(
                world[sel, 0],
                world[sel, 1],
                s=3.0 * size,
                facecolors="none",
                edgecolors=[cmap(b % 10)],
                linewidths=0.6,
                marker="o",
            )
            _footprint(
                ax,
                pose,
                size_m,
                cmap(b % 10),
                f"base {b}: reaches the {int(sel.sum())} of {n} points ringed "
                f"({100 * sel.sum() / max(n, 1):.1f} %)",
            )
        if len(plan.uncovered):
            unc = result.surface.to_world(
                np.column_stack([plan.uncovered, np.zeros(len(plan.uncovered))])
            )
            ax.scatter(unc[:, 0], unc[:, 1], s=8, c="k", marker="x", label="no base reaches")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    held = "" if result.robot.torso_joint is None else f", torso {m.torso:.2f} m"
    ax.set_title(f"reach: {result.robot.name}, {result.tool.name}{held}")
    ax.legend(loc="upper left", fontsize=7, bbox_to_anchor=(1.25, 1.0))
    fig.savefig(str(out_png), dpi=DPI, bbox_inches="tight")
    plt.close(fig)


def figure_multi(multi, out_png: str | Path) -> None:
    """Write the top view of a multi-base plan: each segment's executed contact samples
    (FK with its own base pose) coloured by its base, every chosen base footprint, the
    table outline and the contact waypoints no base reaches."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=FIGSIZE)
    table = np.vstack([table_corners(multi.surface), table_corners(multi.surface)[:1]])
    ax.plot(table[:, 0], table[:, 1], color="k", lw=1.0, label="table")
    cmap = plt.get_cmap("tab10")
    for seg in multi.segments:
        traj = seg.plan.trajectory
        idx = np.flatnonzero(traj.contact)
        pos, _ = seg.plan.robot.fk_many(traj.positions[idx], seg.plan.tool.offset)
        colour = cmap(seg.base_index % 10)
        ax.plot(pos[:, 0], pos[:, 1], ".", ms=1.0, color=colour)
    share = {seg.base_index: seg.plan.coverage for seg in multi.segments}
    for b, pose in enumerate(multi.poses):
        label = f"base {b}" + (
            f": its segment covers {100 * share[b]:.1f} %" if b in share else ": no segment"
        )
        _footprint(ax, pose, multi.segments[0].plan.robot.footprint, cmap(b % 10), label)
    if len(multi.unreached_points):
        pts = np.column_stack([multi.unreached_points, np.zeros(len(multi.unreached_points))])
        unc = multi.surface.to_world(pts)
        ax.scatter(unc[:, 0], unc[:, 1], s=6, c="k", marker="x", label="no base reaches")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    n = len(multi.poses)
    robot = multi.segments[0].plan.robot.name if multi.segments else "?"
    ax.set_title(
        f"multi-base plan: {robot}, {multi.tool.name}, {n} base{'' if n == 1 else 's'}, "
        f"union coverage {100 * multi.coverage:.1f} %"
    )
    ax.legend(loc="upper left", fontsize=7, bbox_to_anchor=(1.02, 1.0))
    fig.savefig(str(out_png), dpi=DPI, bbox_inches="tight")
    plt.close(fig)
