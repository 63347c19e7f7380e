"""Running batches: outputs, resume, failure isolation, atomic folders, progress, CLI."""

from __future__ import annotations

import csv
import io
import json
import os
from pathlib import Path

import pytest

from planner.batch import LocalPool, run, run_cli
from planner.batch.progress import Progress
from planner.batch.resume import FAILED_DIR
from test_batch_fakes import FAST, jobs_yaml, make_project


def summary(outdir: Path) -> dict[str, dict[str, str]]:
    with open(outdir / "summary.csv", newline="") as fh:
        return {row["id"]: row for row in csv.DictReader(fh)}


def folders(outdir: Path) -> list[str]:
    return sorted(p.name for p in outdir.iterdir() if p.is_dir())


def test_outputs_manifest_and_summary(tmp_path: Path) -> None:
    root = make_project(tmp_path / "p", ["small", "large"], demo=True)
    jobs = root / "jobs.yaml"
    jobs.write_text(
        "jobs:\n"
        "  - {id: a, demo: sponge.csv, training_surface: training.yaml,"
        " surfaces: [tables/small.yaml, tables/large.yaml], tool: sponge, torso: 0.2}\n"
        "  - {id: b, pattern: sponge.pattern.json, surfaces: [tables/small.yaml]}\n"
    )
    out = tmp_path / "out"
    result = run(jobs, out, executor="inline", progress=False, stages=FAST)
    assert result.exit_code == 0 and [r.status for r in result.rows] == ["ok", "ok"]
    assert folders(out) == ["a", "b"]
    names = sorted(p.name for p in (out / "a").iterdir())
    assert names == sorted(
        ["pattern.json", "job.json"]
        + [f"{s}.{k}" for s in ("small", "large") for k in ("path.csv", "plan.json", "check.json")]
    )
    manifest = json.loads((out / "a" / "job.json").read_text())
    assert manifest["status"] == "ok" and len(manifest["hash"]) == 64
    assert set(manifest["outputs"]) == set(names) - {"job.json"}
    assert set(manifest["inputs"]) == {"demo", "training_surface", "surfaces[0]", "surfaces[1]"}
    plan = json.loads((out / "a" / "small.plan.json").read_text())
    assert plan["request"] == {
        "robot": None,
        "tool": "sponge",
        "torso": 0.2,
        "rate": 100.0,
        "base_pose": None,
    }
    assert (
        json.loads((out / "b" / "small.plan.json").read_text())["request"]["tool"] == "sponge"
    )  # by class
    rows = summary(out)
    assert rows["a"]["status"] == "ok" and rows["a"]["exit_code"] == "0"
    assert float(rows["a"]["duration_s"]) == pytest.approx(2 * 100 * 0.12 * 0.1)
    assert rows["a"]["waypoints"] == "20" and rows["a"]["coverage"] == "0.9"
    assert rows["a"]["worker"].endswith(f":{os.getpid()}")


def test_resume_skips_unchanged_and_reruns_changed_inputs(tmp_path: Path) -> None:
    root = make_project(tmp_path / "p", ["s1", "s2", "s3"])
    jobs = jobs_yaml(root, {"j1": ["s1"], "j2": ["s2"], "j3": ["s3"]})
    out = tmp_path / "out"
    first = run(jobs, out, executor="inline", progress=False, stages=FAST)
    assert [r.status for r in first.rows] == ["ok"] * 3
    before = {j: (out / j / "job.json").stat().st_mtime_ns for j in ("j1", "j2", "j3")}
    again = run(jobs, out, executor="inline", progress=False, stages=FAST)
    assert [r.status for r in again.rows] == ["skipped"] * 3 and again.exit_code == 0
    assert again.rows[0].duration_s == first.rows[0].duration_s  # from the manifest
    (root / "tables" / "s2.yaml").write_text("size: [0.2, 0.1]\norigin: [0.5, -0.45, 0.65]\n")
    third = run(jobs, out, executor="inline", progress=False, stages=FAST)
    assert [r.status for r in third.rows] == ["skipped", "ok", "skipped"]
    assert (out / "j1" / "job.json").stat().st_mtime_ns == before["j1"]
    assert json.loads((out / "j2" / "s2.plan.json").read_text())["surface"]["size"] == [0.2, 0.1]
    # an option change is an input change too
    jobs.write_text(jobs.read_text().replace("rate: 100", "rate: 50"))
    assert [
        r.status for r in run(jobs, out, executor="inline", progress=False, stages=FAST).rows
    ] == ["ok"] * 3


def test_failure_isolation_every_error_type_and_a_crashing_worker(tmp_path: Path) -> None:
    kinds = ["good1", "reject", "unreachable", "invalid", "bug", "crash", "failcheck", "good2"]
    root = make_project(tmp_path / "p", kinds)
    jobs = jobs_yaml(root, {k: [k] for k in kinds})
    out = tmp_path / "out"
    result = run(jobs, out, executor=LocalPool(2), progress=False, stages=FAST)
    assert result.exit_code == 5
    got = {r.id: (r.status, r.exit_code) for r in result.rows}
    assert got == {
        "good1": ("ok", 0),
        "reject": ("rejected", 3),
        "unreachable": ("infeasible", 4),
        "invalid": ("invalid", 2),
        "bug": ("error", 1),
        "crash": ("error", 1),
        "failcheck": ("infeasible", 4),
        "good2": ("ok", 0),
    }
    rows = summary(out)
    assert "waypoint 12 (stroke 3)" in rows["unreachable"]["error"]
    assert "ZeroDivisionError" in rows["bug"]["error"] and "\n" not in rows["bug"]["error"]
    assert "worker process died" in rows["crash"]["error"]
    assert "fake_limits" in rows["failcheck"]["error"]
    # a failed job has no folder, only its record; nothing half-built is left behind
    assert folders(out) == sorted([FAILED_DIR, "good1", "good2"])
    assert sorted(p.stem for p in (out / FAILED_DIR).iterdir()) == sorted(
        set(kinds) - {"good1", "good2"}
    )
    record = json.loads((out / FAILED_DIR / "bug.json").read_text())
    assert "Traceback" in record["detail"]["traceback"]
    # failures are kept on a rerun, and rerun with retry_failed
    again = run(jobs, out, executor="inline", progress=False, stages=FAST)
    assert {r.id: r.status for r in again.rows}["reject"] == "rejected"
    assert "not retried" in {r.id: r.error for r in again.rows}["reject"]
    retried = run(jobs, out, executor=LocalPool(1), retry_failed=True, progress=False, stages=FAST)
    assert {r.id: r.status for r in retried.rows}["good1"] == "skipped"
    assert "not retried" not in {r.id: r.error for r in retried.rows}["reject"]


def test_a_fixed_failure_runs_again_and_clears_its_record(tmp_path: Path) -> None:
    root = make_project(tmp_path / "p", ["reject"])
    jobs = jobs_yaml(root, {"j": ["reject"]})
    out = tmp_path / "out"
    assert run(jobs, out, executor="inline", progress=False, stages=FAST).exit_code == 5
    (root / "tables" / "reject.yaml").rename(root / "tables" / "fixed.yaml")
    jobs = jobs_yaml(root, {"j": ["fixed"]})
    result = run(jobs, out, executor="inline", progress=False, stages=FAST)
    assert result.exit_code == 0 and not (out / FAILED_DIR / "j.json").exists()


def test_a_job_that_starts_failing_loses_its_stale_folder(tmp_path: Path) -> None:
    root = make_project(tmp_path / "p", ["good", "bug"])
    out = tmp_path / "out"
    run(jobs_yaml(root, {"j": ["good"]}), out, executor="inline", progress=False, stages=FAST)
    assert (out / "j" / "job.json").exists()
    run(jobs_yaml(root, {"j": ["bug"]}), out, executor="inline", progress=False, stages=FAST)
    assert not (out / "j").exists() and (out / FAILED_DIR / "j.json").exists()


def test_stale_temporary_folders_are_removed(tmp_path: Path) -> None:
    root = make_project(tmp_path / "p", ["s"])
    out = tmp_path / "out"
    (out / ".tmp-j-deadbeef").mkdir(parents=True)
    (out / ".tmp-j-deadbeef" / "pattern.json").write_text("{")
    (out / "j").mkdir()  # a folder without a manifest is not complete
    run(jobs_yaml(root, {"j": ["s"]}), out, executor="inline", progress=False, stages=FAST)
    assert folders(out) == ["j"] and (out / "j" / "job.json").exists()


def test_progress_plain_lines_when_not_a_terminal(tmp_path: Path) -> None:
    root = make_project(tmp_path / "p", ["a", "reject"])
    jobs = jobs_yaml(root, {"a": ["a"], "r": ["reject"]})
    stream = io.StringIO()
    run(jobs, tmp_path / "out", executor="inline", progress=stream, stages=FAST)
    lines = stream.getvalue().splitlines()
    assert lines[0].startswith("cleanplan batch: 2 jobs, 0 already done, 2 to run on inline")
    assert lines[1].startswith("[1/2] a ok ") and lines[1].endswith(" s")
    assert (
        lines[2].startswith("[2/2] r rejected ") and "the tool never leaves the surface" in lines[2]
    )
    assert "\r" not in stream.getvalue()
    # a rerun: the ok job is done, the rejected one failed before and is kept (before: "2
    # already done")
    again = io.StringIO()
    run(jobs, tmp_path / "out", executor="inline", progress=again, stages=FAST)
    assert (
        again.getvalue()
        .splitlines()[0]
        .startswith(
            "cleanplan batch: 2 jobs, 1 already done, 1 failed before (kept: --retry-failed runs "
            "them again), 0 to run on inline"
        )
    )
    stream = io.StringIO()
    run(jobs, tmp_path / "out", executor="inline", progress=stream, stages=FAST)
    assert "[1/2] a skipped" in stream.getvalue()


def test_progress_bar_on_a_terminal() -> None:
    now = [0.0]
    stream = io.StringIO()
    bar = Progress(4, stream, tty=True, clock=lambda: now[0])
    now[0] = 10.0
    bar.update("a", "ok", 10.0)
    now[0] = 20.0
    bar.update("b", "infeasible", 10.0, "waypoint 3 unreachable")
    bar.finish()
    text = stream.getvalue()
    assert text.count("\r") >= 2 and text.endswith("\n")
    assert "b: infeasible: waypoint 3 unreachable\n" in text
    last = text.rstrip("\n").split("\r")[-1]
    assert "2/4 done, 1 failed, 2 remaining, ETA 0:20" in last
    assert bar.eta() == pytest.approx(20.0)


def test_run_cli_prints_the_table_on_stdout_only(
    tmp_path: Path, capsys: pytest.CaptureFixture, monkeypatch: pytest.MonkeyPatch
) -> None:
    import planner.batch.driver as driver

    root = make_project(tmp_path / "p", ["s"])
    jobs = jobs_yaml(root, {"j": ["s"]})
    real_run = driver.run
    monkeypatch.setattr(
        driver, "run", lambda *a, **k: real_run(*a, **k, executor="inline", stages=FAST)
    )
    code = run_cli(jobs, tmp_path / "out")
    out, err = capsys.readouterr()
    assert code == 0
    assert out.splitlines()[0].split() == [
        "id",
        "status",
        "duration",
        "[s]",
        "coverage",
        "waypoints",
        "error",
    ]
    assert "1 jobs: 1 ok, 0 skipped (unchanged), 0 failed" in out
    assert "[1/1] j ok" in err and "[1/1]" not in out


def test_a_second_batch_on_the_same_folder_is_refused(tmp_path: Path) -> None:
    import fcntl

    from planner.errors import InvalidConfig

    root = make_project(tmp_path / "p", ["s"])
    out = tmp_path / "out"
    out.mkdir()
    with open(out / ".lock", "w") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        with pytest.raises(InvalidConfig, match="another batch"):
            run(jobs_yaml(root, {"j": ["s"]}), out, executor="inline", progress=False, stages=FAST)


def test_regression_pool_breaking_between_wait_and_submit(tmp_path: Path) -> None:
    """Crashes among quick jobs: the pool often breaks while the next job is submitted."""
    kinds = ["crash1", "ok1", "ok2", "crash2", "ok3", "ok4", "crash3", "ok5"]
    root = make_project(tmp_path / "p", kinds)
    result = run(
        jobs_yaml(root, {k: [k] for k in kinds}),
        tmp_path / "out",
        executor=LocalPool(2),
        progress=False,
        stages=FAST,
    )
    assert {r.id: r.status for r in result.rows} == {
        k: "error" if k.startswith("crash") else "ok" for k in kinds
    }
    assert folders(tmp_path / "out") == sorted(
        [FAILED_DIR] + [k for k in kinds if k.startswith("ok")]
    )


def test_a_closed_progress_stream_does_not_stop_the_batch(tmp_path) -> None:
    """Progress lines to a pipe whose reader left (`cleanplan batch ... 2>&1 | head -2`): the
    batch runs on and writes its summary (before: BrokenPipeError, exit 1)."""
    from planner.batch.progress import Progress

    class Closed:
        def write(self, text):
            raise BrokenPipeError(32, "Broken pipe")

        def flush(self):
            raise BrokenPipeError(32, "Broken pipe")

        def isatty(self):
            return False

    report = Progress(3, Closed())
    report.header("cleanplan batch: 3 jobs")
    report.update("a", "ok", 1.0, None)
    report.finish()
    assert report.stream is None
