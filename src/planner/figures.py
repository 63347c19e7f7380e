"""Figures (PNG) for every stage. The only module that imports matplotlib.

Each function takes the data objects of a stage and a file name, draws with the
non-interactive Agg backend and writes the PNG atomically. Surface-frame plots use
metres on both axes with an equal aspect ratio.
"""

from __future__ import annotations

import io
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402

from extraction import CleaningPattern, Surface  # noqa: E402
from extraction.io_atomic import write_bytes_atomic  # noqa: E402

from .path import SurfacePath  # noqa: E402

#: Resolution of written figures [dots per inch].
DPI = 110


def _save(fig: Any, out: str | Path) -> None:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI, bbox_inches="tight", metadata={"Software": None})
    plt.close(fig)
    write_bytes_atomic(Path(out), buf.getvalue())


def _draw_surface(ax: Any, surface: Surface, **kw: Any) -> None:
    L, W = surface.size
    style = {"fill": True, "facecolor": "0.92", "edgecolor": "0.4", "lw": 1.0}
    style.update(kw)
    ax.add_patch(Rectangle((0, 0), L, W, **style))


def _draw_path(
    ax: Any, path: SurfacePath, surface: Surface, *, color: str = "C3", label: str | None = "path"
) -> None:
    pts = surface.to_surface(path.position)
    for k, sl in enumerate(path.stroke_slices()):
        seg = pts[sl]
        ax.plot(seg[:, 0], seg[:, 1], "-", color=color, lw=1.0, label=label if k == 0 else None)
        ax.plot(seg[0, 0], seg[0, 1], "o", color=color, ms=3)
    lift = ~path.contact
    if np.any(lift):
        # a transfer leg joins consecutive samples of which at least one is off the surface
        legs = np.flatnonzero(lift[1:] | lift[:-1])
        xs = np.full(3 * legs.size, np.nan)
        ys = np.full(3 * legs.size, np.nan)
        xs[0::3], xs[1::3] = pts[legs, 0], pts[legs + 1, 0]
        ys[0::3], ys[1::3] = pts[legs, 1], pts[legs + 1, 1]
        ax.plot(xs, ys, ":", color="0.5", lw=0.6, label="lifts and transfers")


def figure_paths(
    pattern: CleaningPattern, targets: Sequence[tuple[Surface, SurfacePath]], out: str | Path
) -> None:
    """Paths synthesized on target surfaces (the paper's Fig. 8).

    Each panel shows a target in grey, the training surface's size in green for
    scale, the contact strokes (dots at their starts) and the lifts.
    """
    n = len(targets)
    fig, axes = plt.subplots(1, n, figsize=(4.2 * n, 4.0), squeeze=False)
    train = pattern.training_surface
    for ax, (target, path) in zip(axes[0], targets, strict=True):
        _draw_surface(ax, target)
        ax.add_patch(
            Rectangle(
                (0, 0),
                *train.size,
                fill=False,
                edgecolor="C2",
                lw=1.2,
                ls="--",
                label="training surface size",
            )
        )
        _draw_path(ax, path, target)
        L, W = target.size
        ax.set_title(f"{L:.2f} m x {W:.2f} m, {path.n_strokes} strokes")
        ax.set_xlabel("surface x [m]")
        ax.set_ylabel("surface y [m]")
        ax.set_aspect("equal")
        pad = 0.03
        ax.set_xlim(-pad, max(L, train.size[0]) + pad)
        ax.set_ylim(-pad, max(W, train.size[1]) + pad)
    # under the panels: the legend covers no stroke
    axes[0][0].legend(
        loc="upper left", bbox_to_anchor=(0.0, -0.14), fontsize=7, ncol=2, frameon=False
    )
    things = "surface" if n == 1 else "surfaces"
    fig.suptitle(
        f"{pattern.tool_class} pattern ({pattern.repetitions} strokes demonstrated) tiled on {n} {things}"
    )
    _save(fig, out)


def figure_overlay(
    demo_points_surface: np.ndarray,
    demo_contact: np.ndarray,
    path: SurfacePath,
    surface: Surface,
    out: str | Path,
) -> None:
    """The demonstration (blue) overlaid with the synthesized path (red), top view (Fig. 7)."""
    fig, ax = plt.subplots(figsize=(5.5, 4.5))
    _draw_surface(ax, surface)
    d = demo_points_surface
    ax.plot(d[:, 0], d[:, 1], "-", color="C0", lw=0.4, alpha=0.35)
    dc = np.where(demo_contact, d[:, 1], np.nan)
    ax.plot(d[:, 0], dc, "-", color="C0", lw=0.8, label="demonstration (contact)")
    _draw_path(ax, path, surface, color="C3", label="synthesized")
    ax.set_aspect("equal")
    ax.set_xlabel("surface x [m]")
    ax.set_ylabel("surface y [m]")
    ax.legend(loc="upper left", fontsize=7, framealpha=0.8)
    ax.set_title("demonstration vs synthesized path, training surface")
    _save(fig, out)


def figure_coverage(score: Any, out: str | Path) -> None:
    """Coverage map: swept area, the 10 x 10 grid and the cells that count as clean."""
    cov = score.coverage
    surface = score.surface
    L, W = surface.size
    fig, ax = plt.subplots(figsize=(5.5, 4.5))
    ax.imshow(
        cov.raster.astype(float),
        origin="lower",
        extent=(0, L, 0, W),
        cmap="Blues",
        vmin=0,
        vmax=1.6,
        interpolation="nearest",
    )
    g = cov.cells.shape[0]
    for i in range(g):
        for j in range(cov.cells.shape[1]):
            frac = cov.cells[i, j]
            x0, y0 = j * L / cov.cells.shape[1], i * W / g
            clean = frac >= cov.params.clean_fraction
            ax.add_patch(
                Rectangle(
                    (x0, y0),
                    L / cov.cells.shape[1],
                    W / g,
                    fill=False,
                    edgecolor="C2" if clean else "C3",
                    lw=0.6,
                )
            )
            ax.text(
                x0 + 0.5 * L / cov.cells.shape[1],
                y0 + 0.5 * W / g,
                f"{100 * frac:.0f}",
                ha="center",
                va="center",
                fontsize=7,
                color="0.1",
            )
    ax.set_xlim(0, L)
    ax.set_ylim(0, W)
    ax.set_aspect("equal")
    ax.set_xlabel("surface x [m]")
    ax.set_ylabel("surface y [m]")
    source = getattr(score, "source", None)
    named = f"{Path(source).name}: " if source and source != "<memory>" else ""
    ax.set_title(
        f"{named}{score.kind} with {score.tool.name} on a {L:.2f} x {W:.2f} m surface\n"
        f"coverage {100 * cov.fraction:.1f} %, grid {100 * cov.grid_score:.0f} % clean",
        fontsize=9,
    )
    clean = f"clean cell (>= {100 * cov.params.clean_fraction:.0f} % covered)"
    keys = [
        Rectangle(
            (0, 0), 1, 1, facecolor=plt.get_cmap("Blues")(1 / 1.6), label="swept by the tool"
        ),
        Rectangle((0, 0), 1, 1, fill=False, edgecolor="C2", label=clean),
        Rectangle((0, 0), 1, 1, fill=False, edgecolor="C3", label="cell not clean"),
    ]
    ax.legend(
        handles=keys,
        fontsize=7,
        loc="upper center",
        bbox_to_anchor=(0.5, -0.13),
        ncol=3,
        frameon=False,
        title="numbers: % of each cell covered",
        title_fontsize=7,
    )
    _save(fig, out)


def figure_extraction(result: Any, demo: Any, out: str | Path) -> None:
    """Segmentation and pattern of one demonstration (the paper's Figs. 4 and 5).

    Panels: the contact-direction coordinate over time with the lift-off peaks and
    the trimmed application segments; the application and repetition coordinates of
    each application segment over time (the line fits of Sec. III-D); the top view
    with the repetitions; and the extracted pattern with its candidates.
    """
    seg = result.segmentation
    d = result.directions
    p = result.pattern
    t, pts = seg.t, seg.points
    fig, axes = plt.subplots(2, 2, figsize=(11, 7.5))

    ax = axes[0][0]
    ax.plot(t, pts[:, 2], "-", color="0.3", lw=0.7, label="z (contact direction)")
    for k, (a, b) in enumerate(seg.applications):
        ax.plot(
            t[a:b], pts[a:b, 2], "-", color="C2", lw=1.5, label="application" if k == 0 else None
        )
    if len(seg.lift_peaks):
        ax.plot(t[seg.lift_peaks], pts[seg.lift_peaks, 2], "v", color="C3", label="lift-off peaks")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("height above surface [m]")
    ax.set_title("segmentation (Fig. 4)")
    lo, hi = ax.get_ylim()
    ax.set_ylim(lo, hi + 0.3 * (hi - lo))  # headroom: the legend covers no lift-off peak
    ax.legend(fontsize=7, loc="upper right", ncol=3)

    ax = axes[0][1]
    e = np.column_stack([d.e_a, d.e_r])
    for k, (a, b) in enumerate(seg.applications):
        ar = pts[a:b, :2] @ e
        ax.plot(
            t[a:b], ar[:, 0], "-", color="C0", lw=1.0, label="a (application)" if k == 0 else None
        )
        ax.plot(
            t[a:b], ar[:, 1], "-", color="C1", lw=1.0, label="r (repetition)" if k == 0 else None
        )
    ax.set_xlabel("time [s]")
    ax.set_ylabel("coordinate [m]")
    sign = {1: "+", -1: "-"}
    ax.set_title(
        f"directions: application {sign[p.application_sign]}{p.application_axis}, "
        f"repetition {sign[p.repetition_sign]}{p.repetition_axis}"
    )
    ax.legend(fontsize=7)

    ax = axes[1][0]
    _draw_surface(ax, result.surface)
    ax.plot(pts[:, 0], pts[:, 1], "-", color="0.6", lw=0.4)
    for k, (a, b) in enumerate(seg.applications):
        ax.plot(pts[a:b, 0], pts[a:b, 1], "-", lw=1.0, color=f"C{k % 10}")
    ax.set_aspect("equal")
    ax.set_xlabel("surface x [m]")
    ax.set_ylabel("surface y [m]")
    ax.set_title(f"{p.repetitions} repetitions on the training surface")

    ax = axes[1][1]
    kinds = set()
    r_values = [p.points[:, 1]]
    for c in result.candidates:
        if c.status == "chosen":
            continue
        ar = pts[c.start : c.stop, :2] @ e
        if len(ar):
            ar = ar - ar[0]
            kinds.add(c.status == "rejected")
            r_values.append(ar[:, 1])
            ax.plot(
                ar[:, 0] * c_sign(c),
                ar[:, 1],
                "-",
                lw=0.5,
                color="C3" if c.status == "rejected" else "0.7",
            )
    ax.plot(p.points[:, 0], p.points[:, 1], "-", color="C0", lw=2.0, label="chosen pattern")
    if False in kinds:
        ax.plot([], [], "-", color="0.7", label="accepted candidates")
    if True in kinds:
        ax.plot([], [], "-", color="C3", label="rejected candidates")
    ax.set_xlabel("a [m]")
    # Equal axes, unless the pattern is nearly a line (a uni-directional stroke): then r
    # is drawn to a larger scale, said on its axis, so that the panel is not a sliver.
    r_all = np.concatenate(r_values)
    span_a = max(float(np.ptp(p.points[:, 0])), 1e-3)
    span_r = float(np.ptp(r_all))
    if span_r >= PATTERN_MIN_ASPECT * span_a:
        ax.set_aspect("equal")
        ax.set_ylabel("r [m]")
    else:
        half = 0.5 * PATTERN_MIN_ASPECT * span_a
        mid = 0.5 * (float(r_all.min()) + float(r_all.max()))
        ax.set_ylim(mid - half, mid + half)
        box, (width, height) = ax.get_position(), fig.get_size_inches()
        # metres per inch along a over metres per inch along r: how much r is enlarged
        scale = (span_a / (box.width * width)) / (2.0 * half / (box.height * height))
        ax.set_ylabel(f"r [m] (not to scale: x{scale:.0f})" if scale > 1.5 else "r [m]")
    ax.set_title(
        f"pattern (Fig. 5): {p.tool_class}, {p.application_length * 100:.1f} cm long",
        fontsize=10,
    )
    # under the panel: neither the title nor the pattern is covered
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.18), ncol=3, frameon=False)
    fig.tight_layout()
    _save(fig, out)


#: The pattern panel of the extraction figure keeps equal axes while the pattern's
#: extent across its application direction is at least this part of its length [-];
#: a flatter one (a uni-directional stroke) gets r drawn to a larger scale.
PATTERN_MIN_ASPECT = 0.35


def c_sign(candidate: Any) -> float:
    """+1, or -1 when a candidate's net progress along a is negative (a reversed stroke)."""
    return 1.0 if candidate.a_displacement >= 0 else -1.0


def figure_plan(plan: Any, out: str | Path) -> None:
    """A plan at a glance: joints against their limits, and the executed contact path.

    Positions are shown as a fraction of each joint's range, so the black 0 and 1 lines
    are its limits (continuous joints, which have none, in radians on the right-hand
    axis, dashed, kept clear of those lines); velocities, accelerations and jerks as a
    fraction of their limits, so the black +-1 lines are the limits. The jerk is the
    finite difference of the sampled accelerations (the planner's proof of the jerk
    limit runs at 1 kHz: ``report.timings.proof``). The top view replays the
    trajectory's samples by forward kinematics onto the surface.
    """
    traj, robot, tool, surface = plan.trajectory, plan.robot, plan.tool, plan.surface
    t = traj.time
    fig = plt.figure(figsize=(12, 9))
    grid = fig.add_gridspec(4, 2, width_ratios=(1.6, 1.0))
    prefix = os.path.commonprefix(list(traj.joint_names))
    prefix = prefix[: prefix.rfind("_") + 1]  # a shared side prefix such as "r_", whole
    names = [n.removeprefix(prefix).removesuffix("_joint") or n for n in traj.joint_names]

    ax = fig.add_subplot(grid[0, 0])
    twin = ax.twinx() if np.any(robot.continuous) else None
    for j, name in enumerate(names):
        if robot.continuous[j] and twin is not None:
            twin.plot(t, traj.positions[:, j], "--", lw=0.8, color=f"C{j}")
            ax.plot([], [], "--", lw=0.8, color=f"C{j}", label=f"{name} [rad, right]")
        else:
            lo, hi = robot.lower[j], robot.upper[j]
            ax.plot(t, (traj.positions[:, j] - lo) / (hi - lo), lw=0.8, color=f"C{j}", label=name)
    ax.axhline(0, color="k", lw=0.7)
    ax.axhline(1, color="k", lw=0.7)
    ax.plot([], [], color="k", lw=0.7, label="joint limits")
    ax.set_ylim(-0.1, 1.1)
    ax.set_ylabel("position / range")
    if twin is not None:
        # the continuous joints' data in the middle 60 % of the axis, clear of the limit
        # lines of the other joints (at 8 % and 92 % of its height)
        values = traj.positions[:, np.asarray(robot.continuous, dtype=bool)]
        lo, hi = float(values.min()), float(values.max())
        pad = max(hi - lo, 0.5) / 0.6 * 0.2
        twin.set_ylim(lo - pad, hi + pad)
        twin.set_ylabel("continuous joints [rad]")
    ax.legend(fontsize=6, ncol=4, loc="upper right", framealpha=0.8)
    L, W = surface.size
    ax.set_title(
        f"{robot.name}, {tool.name} on a {L:.2f} x {W:.2f} m surface: {traj.duration:.1f} s, "
        f"{len(traj)} samples at {1 / traj.period:.0f} Hz",
        fontsize=9,
    )

    jerk = np.diff(traj.accelerations, axis=0) / traj.period
    rows = (
        (t, traj.velocities, robot.velocity, "velocity / limit"),
        (t, traj.accelerations, robot.acceleration, "acceleration / limit"),
        (0.5 * (t[1:] + t[:-1]), jerk, robot.jerk, "jerk / limit\n(finite difference)"),
    )
    for row, (times, values, limit, label) in enumerate(rows, start=1):
        ax = fig.add_subplot(grid[row, 0])
        for j in range(values.shape[1]):
            ax.plot(times, values[:, j] / limit[j], lw=0.6, color=f"C{j}")
        ax.axhline(1, color="k", lw=0.7)
        ax.axhline(-1, color="k", lw=0.7)
        ax.set_ylim(-1.15, 1.15)
        ax.set_ylabel(label, fontsize=8)
        if row == len(rows):
            ax.set_xlabel("time [s]")
        on = traj.contact.astype(float)
        ax.fill_between(
            t, -1.15, 1.15, where=on > 0, color="C2", alpha=0.08, lw=0, label="tool on the surface"
        )
        if row == 1:  # one key for the three rows
            ax.plot([], [], color="k", lw=0.7, label="limit")
            ax.legend(fontsize=6, loc="lower right", ncol=2, framealpha=0.8)

    ax = fig.add_subplot(grid[:, 1])
    _draw_surface(ax, surface)
    pos, _ = robot.fk_many(traj.positions, tool.offset)
    pts = surface.to_surface(pos)
    air = np.where(traj.contact, np.nan, pts[:, 0])
    ax.plot(air, pts[:, 1], ":", color="0.5", lw=0.6, label="tool in the air")
    on = np.where(traj.contact, pts[:, 0], np.nan)
    ax.plot(on, pts[:, 1], "-", color="C3", lw=0.8, label="executed contact (FK)")
    # the whole motion in view (the approach and the transfers reach past the surface)
    margin = 0.05
    ax.set_xlim(
        min(-margin, float(pts[:, 0].min()) - 0.02), max(L + margin, float(pts[:, 0].max()) + 0.02)
    )
    ax.set_ylim(
        min(-margin, float(pts[:, 1].min()) - 0.02), max(W + margin, float(pts[:, 1].max()) + 0.02)
    )
    ax.set_aspect("equal")
    ax.set_xlabel("surface x [m]")
    ax.set_ylabel("surface y [m]")
    ax.set_title(f"{tool.name}: coverage {100 * plan.coverage:.1f} %")
    ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    _save(fig, out)
