"""The URDF and SRDF a job's robot YAML names: shipped by absolute path, and hashed."""

from __future__ import annotations

import csv
import json
from importlib import resources
from pathlib import Path

import yaml

from planner.batch import Stages, run
from planner.batch.jobs import load_jobs
from planner.batch.resume import job_hash, read_inputs
from planner.robot.urdf import find_urdf
from test_batch_fakes import FAST, fake_check, fake_plan, jobs_yaml, make_project


def loading_plan(pattern, surface, request, plan_path, figure_path):
    """The fake plan stage, after building the robot model from the worker's robot YAML."""
    from planner.robot import load_robot

    model = load_robot(request.robot)
    Path(plan_path).with_suffix(".urdf.txt").write_text(str(model.urdf_path))
    return fake_plan(pattern, surface, request, plan_path, figure_path)


def rel_robot(root: Path) -> Path:
    """``robots/myrel.yaml``: the bundled PR2 with copies of its URDF and SRDF beside it,
    named by relative path."""
    folder = root / "robots"
    folder.mkdir(parents=True, exist_ok=True)
    for key in ("urdf", "srdf"):
        original = find_urdf(f"example-robot-data:pr2_description/{key}/pr2.{key}")
        (folder / f"pr2_copy.{key}").write_bytes(original.read_bytes())
    text = (resources.files("planner.robots") / "pr2.yaml").read_text()
    text = text.replace(
        "urdf: example-robot-data:pr2_description/urdf/pr2.urdf", "urdf: pr2_copy.urdf"
    ).replace("srdf: example-robot-data:pr2_description/srdf/pr2.srdf", "srdf: pr2_copy.srdf")
    assert "pr2_copy.urdf" in text and "pr2_copy.srdf" in text
    (folder / "myrel.yaml").write_text(text)
    return folder / "myrel.yaml"


def statuses(outdir: Path) -> dict[str, str]:
    with open(outdir / "summary.csv", newline="") as fh:
        return {row["id"]: row["status"] for row in csv.DictReader(fh)}


def test_a_robot_yaml_with_relative_urdf_and_srdf_runs_on_the_worker(tmp_path: Path) -> None:
    root = make_project(tmp_path / "p", ["small"])
    robot = rel_robot(root)
    jobs = (
        jobs_yaml(root, {"r1": ["small"]})
        .read_text()
        .replace("defaults: {", "defaults: {robot: robots/myrel.yaml, ")
    )
    (root / "jobs.yaml").write_text(jobs)
    job = load_jobs(root / "jobs.yaml")[0]
    shipped = yaml.safe_load(read_inputs(job)["robot"].content)
    assert shipped["urdf"] == str((robot.parent / "pr2_copy.urdf").resolve())
    assert shipped["srdf"] == str((robot.parent / "pr2_copy.srdf").resolve())
    assert shipped["arm_joints"] == yaml.safe_load(robot.read_text())["arm_joints"]
    out = tmp_path / "out"
    stages = Stages(plan=loading_plan, check=fake_check)
    result = run(root / "jobs.yaml", out, executor="inline", progress=False, stages=stages)
    assert [r.status for r in result.rows] == ["ok"], result.rows
    used = (out / "r1" / "small.plan.urdf.txt").read_text()
    assert Path(used).resolve() == (robot.parent / "pr2_copy.urdf").resolve()


def test_a_robot_yaml_with_bundled_files_is_shipped_unchanged(tmp_path: Path) -> None:
    root = make_project(tmp_path / "p", ["small"])
    jobs = (
        jobs_yaml(root, {"r1": ["small"]})
        .read_text()
        .replace("defaults: {", "defaults: {robot: pr2, ")
    )
    (root / "jobs.yaml").write_text(jobs)
    job = load_jobs(root / "jobs.yaml")[0]
    shipped = read_inputs(job)["robot"]
    assert shipped.content == shipped.path.read_bytes()


def test_editing_the_urdf_reruns_the_job(tmp_path: Path) -> None:
    root = make_project(tmp_path / "p", ["small"])
    robot = rel_robot(root)
    jobs = jobs_yaml(root, {"r1": ["small"], "plain": ["small"]}).read_text()
    jobs = jobs.replace("  - id: plain\n", "  - id: plain\n    robot: pr2\n")
    (root / "jobs.yaml").write_text(
        jobs.replace("defaults: {", "defaults: {robot: robots/myrel.yaml, ")
    )
    out = tmp_path / "out"
    first = run(root / "jobs.yaml", out, executor="inline", progress=False, stages=FAST)
    assert [r.status for r in first.rows] == ["ok", "ok"]
    again = run(root / "jobs.yaml", out, executor="inline", progress=False, stages=FAST)
    assert statuses(out) == {"r1": "skipped", "plain": "skipped"} and again.exit_code == 0
    urdf = robot.parent / "pr2_copy.urdf"
    urdf.write_text(urdf.read_text() + "\n<!-- edited -->\n")
    run(root / "jobs.yaml", out, executor="inline", progress=False, stages=FAST)
    assert statuses(out) == {"r1": "ok", "plain": "skipped"}
    srdf = robot.parent / "pr2_copy.srdf"
    srdf.write_text(srdf.read_text() + "\n<!-- edited -->\n")
    run(root / "jobs.yaml", out, executor="inline", progress=False, stages=FAST)
    assert statuses(out) == {"r1": "ok", "plain": "skipped"}
    job = load_jobs(root / "jobs.yaml")[0]
    manifest = json.loads((out / "r1" / "job.json").read_text())
    assert manifest["hash"] == job_hash(job, read_inputs(job))


def test_the_hash_covers_a_bundled_robots_urdf(monkeypatch) -> None:
    from planner.batch import resume
    from planner.batch.jobs import Job

    job = Job(id="x", surfaces=())
    before = job_hash(job, {})
    real = resume._sha256_file
    monkeypatch.setattr(
        resume, "_sha256_file", lambda p: "changed" if p.suffix == ".urdf" else real(p)
    )
    assert job_hash(job, {}) != before


def test_a_robot_yaml_jobs_check_report_is_the_same_bytes_twice(tmp_path: Path) -> None:
    """The check report names the robot file it read: the submitter's path, not the
    worker's private copy (before: a deleted /tmp/cleanplan-<id>-<random>/inputs/... path,
    different bytes on every run)."""
    from planner.batch.executors import LocalPool

    root = make_project(tmp_path / "p", ["small"])
    robot = root / "robots" / "pr2.yaml"
    robot.parent.mkdir()
    robot.write_text((resources.files("planner.robots") / "pr2.yaml").read_text())
    jobs = jobs_yaml(root, {"r": ["small"]})
    jobs.write_text(jobs.read_text().replace("defaults: {", "defaults: {robot: robots/pr2.yaml, "))
    runs = [run(jobs, tmp_path / f"out{k}", executor=LocalPool(1), progress=False) for k in (1, 2)]
    assert [r.status for r in runs[0].rows] == ["ok"]
    first, second = (tmp_path / f"out{k}" / "r" / "small.check.json" for k in (1, 2))
    assert first.read_bytes() == second.read_bytes()
    text = first.read_text()
    assert str(robot) in text and "cleanplan-r-" not in text
