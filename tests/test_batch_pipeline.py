"""End to end with the real stages: extraction, tiling, planning and the independent check."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from planner.batch import LocalPool, run
from test_batch_fakes import FAST, make_project

#: A surface far out of the PR2's reach (3 m in front of the base).
FAR = "size: [0.12, 0.1]\norigin: [3.0, -0.05, 0.7]\nyaw: 0.0\n"


def test_real_batch_plans_checks_and_resumes(tmp_path: Path) -> None:
    root = make_project(tmp_path / "p", ["small"], demo=True)
    (root / "tables" / "far.yaml").write_text(FAR)
    jobs = root / "jobs.yaml"
    jobs.write_text(
        "defaults: {rate: 100}\n"
        "jobs:\n"
        "  - {id: demo-small, demo: sponge.csv, training_surface: training.yaml,"
        " surfaces: [tables/small.yaml], tool: sponge}\n"
        "  - {id: far, pattern: sponge.pattern.json, surfaces: [tables/far.yaml]}\n"
    )
    out = tmp_path / "out"
    result = run(jobs, out, executor=LocalPool(2), progress=False)
    rows = {r.id: r for r in result.rows}
    assert result.exit_code == 5
    assert rows["demo-small"].status == "ok", rows["demo-small"].error
    assert rows["far"].status == "infeasible" and rows["far"].exit_code == 4
    assert "unreachable" in rows["far"].error
    plan = json.loads((out / "demo-small" / "small.plan.json").read_text())
    assert plan["format"] == "cleanplan.joint_trajectory/1" and plan["tool"]["name"] == "sponge"
    check = json.loads((out / "demo-small" / "small.check.json").read_text())
    assert check["passed"] is True
    ok = rows["demo-small"]
    assert ok.duration_s > 0 and 0 < ok.coverage <= 1 and ok.waypoints > 0
    assert 0 < ok.planning_time_s < ok.wall_time_s
    assert ok.duration_s == pytest.approx(plan["points"][-1]["time_from_start"], abs=0.02)
    again = run(jobs, out, executor="inline", progress=False)
    assert [r.status for r in again.rows] == ["skipped", "infeasible"]


def test_figures_on_request(tmp_path: Path) -> None:
    root = make_project(tmp_path / "p", ["small"])
    jobs = root / "jobs.yaml"
    jobs.write_text(
        "jobs:\n  - {id: f, pattern: sponge.pattern.json, surfaces: [tables/small.yaml],"
        " figures: true}\n"
    )
    result = run(jobs, tmp_path / "out", executor="inline", progress=False, stages=FAST)
    assert result.exit_code == 0
    assert (tmp_path / "out" / "f" / "small.path.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_synthesize_stage_tiles_the_path_the_plan_stage_tracks(monkeypatch) -> None:
    """A job's ``<stem>.path.csv`` is the tiling its plan tracks: the stage tiled with the
    sponge's whole 0.09 x 0.06 m footprint where the plan counts on a 0.06 m square."""
    from importlib.resources import files

    import numpy as np

    import planner.pipeline as pipeline
    from extraction import extract_pattern, load_demonstration, load_surface
    from planner.batch.stages import synthesize_stage

    samples = files("extraction.samples")
    demo = load_demonstration(str(samples / "sponge.csv"))
    pattern = extract_pattern(demo, load_surface(str(samples / "training.yaml"))).pattern
    table = load_surface(str(files("planner.examples") / "table.yaml"))
    tracked = {}

    class Tiled(Exception):
        pass

    def stop(path, *args, **kwargs):
        tracked["path"] = path
        raise Tiled

    monkeypatch.setattr(pipeline, "plan_path", stop)
    with pytest.raises(Tiled):
        pipeline.plan_pattern(pattern, table, pipeline.PlanOptions(tool="sponge"))
    path = synthesize_stage(pattern, table, "sponge")
    assert path.n_strokes == tracked["path"].n_strokes
    assert np.array_equal(path.position, tracked["path"].position)
