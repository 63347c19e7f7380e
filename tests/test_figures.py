"""What the figures draw: the plan figure's panels, limits and title (read from the
matplotlib figure before it is saved)."""

from __future__ import annotations

import matplotlib
import numpy as np
import pytest

from conftest import small_sponge_plan
from planner import figures


def _figure_of(draw, monkeypatch, tmp_path):
    saved = []
    real = figures._save

    def keep(fig, out):
        saved.append(fig)
        real(fig, out)

    monkeypatch.setattr(figures, "_save", keep)
    draw(tmp_path / "f.png")
    assert (tmp_path / "f.png").stat().st_size > 10_000
    (fig,) = saved
    return fig


def test_plan_figure_panels_limits_and_title(monkeypatch, tmp_path):
    plan = small_sponge_plan()
    fig = _figure_of(lambda out: figures.figure_plan(plan, out), monkeypatch, tmp_path)
    labels = [ax.get_ylabel() for ax in fig.axes]
    assert "jerk / limit\n(finite difference)" in labels  # the jerk-limited strokes' limit
    assert "velocity / limit" in labels and "acceleration / limit" in labels
    title = fig.axes[0].get_title()
    assert title.startswith("pr2, sponge on a ") and "m surface" in title
    # the limit lines are black, not a joint's colour (C3 was the elbow's)
    for ax in fig.axes[:5]:
        for line in ax.get_lines():
            x, y = np.asarray(line.get_xdata()), np.asarray(line.get_ydata(), dtype=float)
            if x.size == 2 and np.ptp(y) == 0.0 and abs(y[0]) in (0.0, 1.0):
                assert matplotlib.colors.to_hex(line.get_color()) == "#000000"
    # the continuous joints (right-hand axis) stay clear of the 0 / 1 limit lines of the
    # others: their data spans the middle 60 % of the axis
    position, twin = fig.axes[0], fig.axes[1]
    assert twin.get_ylabel() == "continuous joints [rad]"
    lo, hi = twin.get_ylim()
    continuous = plan.trajectory.positions[:, np.asarray(plan.robot.continuous, dtype=bool)]
    share = (np.array([continuous.min(), continuous.max()]) - lo) / (hi - lo)
    assert np.allclose(share, [0.2, 0.8])
    assert position.get_ylim() == (-0.1, 1.1)  # the 0 / 1 lines at 8 % and 92 %
    # the top view holds the whole motion
    top = fig.axes[-1]
    x0, x1 = top.get_xlim()
    y0, y1 = top.get_ylim()
    pos, _ = plan.robot.fk_many(plan.trajectory.positions, plan.tool.offset)
    pts = plan.surface.to_surface(pos)
    assert x0 <= pts[:, 0].min() and pts[:, 0].max() <= x1
    assert y0 <= pts[:, 1].min() and pts[:, 1].max() <= y1


def _extraction_figure(tool, monkeypatch, tmp_path):
    from importlib import resources

    from extraction import load_demonstration, load_surface
    from extraction.extract import extract_pattern

    samples = resources.files("extraction.samples")
    demo = load_demonstration(str(samples / f"{tool}.csv"))
    result = extract_pattern(demo, load_surface(str(samples / "training.yaml")))
    fig = _figure_of(
        lambda out: figures.figure_extraction(result, demo, out), monkeypatch, tmp_path
    )
    return fig.axes[3], result


def test_a_straight_pattern_is_drawn_to_a_readable_scale(monkeypatch, tmp_path):
    """The sweeper's pattern is nearly a line: r is enlarged, and its axis says so (before:
    equal axes made the panel a sliver under its legend); no legend entry for rejected
    candidates when there are none."""
    ax, result = _extraction_figure("sweeper", monkeypatch, tmp_path)
    assert ax.get_aspect() != 1.0
    assert ax.get_ylabel().startswith("r [m] (not to scale: x")
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    rejected = any(c.status == "rejected" for c in result.candidates)
    assert ("rejected candidates" in labels) == rejected
    lo, hi = ax.get_ylim()
    assert hi - lo == pytest.approx(
        figures.PATTERN_MIN_ASPECT * np.ptp(result.pattern.points[:, 0])
    )


def test_a_looping_pattern_keeps_equal_axes(monkeypatch, tmp_path):
    ax, _ = _extraction_figure("sponge", monkeypatch, tmp_path)
    assert ax.get_aspect() == 1.0 and ax.get_ylabel() == "r [m]"
