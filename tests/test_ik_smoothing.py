"""The optional smoothing NLP: contact constraints kept, smoother joint paths, faster
strokes on a looping pattern, a failed solve keeps the tracked angles."""

from __future__ import annotations

import json

import numpy as np
import pytest

from conftest import sample_pattern
from extraction import Surface
from planner.check import check_plan
from planner.errors import InvalidConfig
from planner.ik import IKParams, solve_ik
from planner.ik.smoothing import SmoothingParams, second_difference, smooth_ik
from planner.pipeline import PlanOptions, choose_tool, get_robot, plan_pattern, write_plan
from planner.tiling import synthesize
from planner.tools import get_tool

#: A reachable surface small enough for a fast test (the sponge's loops on 0.2 x 0.2 m).
SURFACE = Surface((0.2, 0.2), (0.45, -0.35, 0.65))


@pytest.fixture(scope="module")
def sponge(sponge_pattern):
    return sponge_pattern, choose_tool(sponge_pattern, "sponge")


@pytest.fixture(scope="module")
def tracked(sponge):
    pattern, tool = sponge
    path = synthesize(pattern, SURFACE, tool_width=tool.width, tool_depth=tool.width)
    robot = get_robot()
    ik = solve_ik(path, robot, tool.offset, IKParams(), tool_class=tool.tool_class)
    return path, robot, tool, ik


def test_smoothed_runs_keep_every_tolerance_and_their_ends(tracked):
    path, robot, tool, ik = tracked
    params = IKParams()
    res = smooth_ik(ik, path, robot, tool.offset, params, tool.tool_class)
    assert res.report and all(r["accepted"] for r in res.report)
    e = res.ik.errors
    contact = e.contact
    assert e.contact_distance[contact].max() <= params.contact_tolerance
    assert e.tilt[contact].max() <= params.tilt_tolerance
    assert e.in_plane[contact].max() <= params.path_tolerance
    lo, hi = robot.lower + robot.position_margin, robot.upper - robot.position_margin
    limited = ~robot.continuous
    a = res.ik.path.angles
    assert np.all(a[:, limited] >= lo[limited] - 1e-9) and np.all(
        a[:, limited] <= hi[limited] + 1e-9
    )
    for r in res.report:
        rows = slice(r["first"], r["last"] + 1)
        before, after = ik.path.angles[rows], a[rows]
        np.testing.assert_array_equal(after[[0, -1]], before[[0, -1]])
        assert r["second_difference_after"] < 0.9 * r["second_difference_before"]
        assert r["second_difference_after"] == pytest.approx(second_difference(after))
    # transitions are untouched
    stroke = ik.path.stroke >= 0
    np.testing.assert_array_equal(a[~stroke], ik.path.angles[~stroke])


def test_a_failed_solve_keeps_the_tracked_angles(tracked):
    path, robot, tool, ik = tracked
    res = smooth_ik(
        ik, path, robot, tool.offset, IKParams(), tool.tool_class, SmoothingParams(max_iter=1)
    )
    assert res.report and not any(r["accepted"] for r in res.report)
    assert {r["status"] for r in res.report} == {"Maximum_Iterations_Exceeded"}
    np.testing.assert_array_equal(res.ik.path.angles, ik.path.angles)


def test_smoothed_plan_passes_the_check_and_is_shorter(sponge, tmp_path):
    pattern, _ = sponge
    out = {}
    for name, smoothing in (("tracked", None), ("smoothed", SmoothingParams())):
        plan = plan_pattern(pattern, SURFACE, PlanOptions(tool="sponge", smoothing=smoothing))
        write_plan(plan, tmp_path / f"{name}.json")
        report = check_plan(tmp_path / f"{name}.json")
        assert report.passed, report.table()
        out[name] = plan
    assert (
        out["smoothed"].timing_report["stroke_time"] < out["tracked"].timing_report["stroke_time"]
    )
    data = json.loads((tmp_path / "smoothed.json").read_text())
    written = data["report"]["ik"]["smoothing"]
    assert len(written) == len(out["smoothed"].smoothing)
    for w, r in zip(written, out["smoothed"].smoothing, strict=True):
        assert w == {
            k: v if isinstance(v, str) else pytest.approx(v, abs=1e-9) for k, v in r.items()
        }
    assert "smoothing" not in json.loads((tmp_path / "tracked.json").read_text())["report"]["ik"]
    again = plan_pattern(pattern, SURFACE, PlanOptions(tool="sponge", smoothing=SmoothingParams()))
    write_plan(again, tmp_path / "again.json")
    assert (tmp_path / "again.json").read_bytes() == (tmp_path / "smoothed.json").read_bytes()


def test_params_are_validated():
    with pytest.raises(InvalidConfig, match="smoothing.regularization"):
        SmoothingParams(regularization=-1.0)
    with pytest.raises(InvalidConfig, match="smoothing.max_iter"):
        SmoothingParams(max_iter=0)


def test_unidirectional_runs_keep_the_working_direction():
    tool = get_tool("squeegee")
    pattern = sample_pattern("squeegee")
    path = synthesize(pattern, SURFACE, tool_width=tool.width, tool_depth=tool.width)
    robot = get_robot()
    params = IKParams()
    ik = solve_ik(path, robot, tool.offset, params, tool_class=tool.tool_class)
    res = smooth_ik(ik, path, robot, tool.offset, params, tool.tool_class)
    e = res.ik.errors
    assert e.yaw[e.contact].max() <= params.yaw_tolerance


def test_the_smoothing_settings_are_bounded_at_their_edges():
    from planner.ik.smoothing import SMOOTHING_RANGES, SmoothingParams

    for name, (lo, hi) in SMOOTHING_RANGES.items():
        cast = type(getattr(SmoothingParams(), name))
        for ok in (lo, hi):
            assert getattr(SmoothingParams(**{name: cast(ok)}), name) == cast(ok)
        for bad in (
            lo * (1 - 1e-9) if cast is float else lo - 1,
            hi * (1 + 1e-9) if cast is float else hi + 1,
        ):
            if bad <= 0:
                continue  # refused by its own positivity rule
            with pytest.raises(InvalidConfig, match=f"smoothing.{name}"):
                SmoothingParams(**{name: bad})
