"""A batch never deletes what it did not write: foreign job folders, inputs inside job
folders, stray ``.tmp-*`` lookalikes and a user's ``.lock`` are refused or left alone;
a job folder whose outputs were altered is not taken as complete."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from planner import cli
from planner.batch import Stages, run
from planner.batch.resume import FAILED_DIR
from planner.errors import InvalidConfig
from test_batch_fakes import FAST, REACHABLE, fake_check, fake_plan, jobs_yaml, make_project


def snapshot(root: Path) -> dict[str, bytes | str]:
    """Every entry under ``root``: file bytes, link targets, ``"<dir>"`` for folders."""
    out: dict[str, bytes | str] = {}
    for p in sorted(root.rglob("*")):
        key = str(p.relative_to(root))
        if p.is_symlink():
            out[key] = f"-> {os.readlink(p)}"
        elif p.is_dir():
            out[key] = "<dir>"
        else:
            out[key] = p.read_bytes()
    return out


def one_error_line(err: str) -> str:
    assert "Traceback" not in err
    lines = err.splitlines()
    assert len(lines) == 1, err
    return lines[0]


def test_regression_a_folder_holding_the_jobs_own_inputs_is_kept(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    """The reviewer's repro: job 'inputs' with its inputs in ./inputs/, -o ."""
    root = tmp_path / "proj"
    make_project(tmp_path / "src", [])
    (root / "inputs").mkdir(parents=True)
    (root / "inputs" / "p.json").write_bytes(
        (tmp_path / "src" / "sponge.pattern.json").read_bytes()
    )
    (root / "inputs" / "tiny.yaml").write_text(REACHABLE)
    (root / "inputs" / "notes.txt").write_text("mine\n")
    jobs = root / "jobs.yaml"
    jobs.write_text(
        "jobs:\n  - {id: inputs, pattern: inputs/p.json, surfaces: [inputs/tiny.yaml]}\n"
    )
    before = snapshot(root)
    assert cli.main(["batch", str(jobs), "-o", str(root), "--workers", "1"]) == 2
    out, err = capsys.readouterr()
    line = one_error_line(err)
    assert out == ""
    assert line.startswith("cleanplan batch: job 'inputs', input 'pattern': ")
    assert str(root / "inputs") in line and "move the input or choose another -o" in line
    assert snapshot(root) == before  # nothing deleted, nothing written (no summary or lock)


@pytest.mark.parametrize("failing", [False, True])
def test_a_foreign_folder_named_like_a_job_is_refused_before_any_work(
    tmp_path: Path, capsys: pytest.CaptureFixture, failing: bool
) -> None:
    stem = "reject" if failing else "s"
    root = make_project(tmp_path / "p", ["s", stem])
    jobs = jobs_yaml(root, {"ok": ["s"], "j": [stem]})
    out = tmp_path / "out"
    (out / "j").mkdir(parents=True)
    (out / "j" / "notes.txt").write_text("mine\n")
    (out / "j" / "pattern.json").write_text("{}\n")
    before = snapshot(out)
    assert cli.main(["batch", str(jobs), "-o", str(out), "--workers", "1"]) == 2
    line = one_error_line(capsys.readouterr()[1])
    assert line.startswith(f"cleanplan batch: job 'j': {out / 'j'} holds notes.txt, pattern.json,")
    assert snapshot(out) == before  # not even job 'ok' ran: no folder, summary or lock
    with pytest.raises(InvalidConfig, match="which cleanplan batch did not write"):
        run(jobs, out, executor="inline", progress=False, stages=FAST)
    assert snapshot(out) == before


def test_a_link_or_a_file_named_like_a_job_is_refused(tmp_path: Path) -> None:
    root = make_project(tmp_path / "p", ["s"])
    jobs = jobs_yaml(root, {"j": ["s"]})
    out = tmp_path / "out"
    out.mkdir()
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / "data.txt").write_text("keep\n")
    (out / "j").symlink_to(elsewhere)
    before = snapshot(tmp_path)
    with pytest.raises(InvalidConfig, match=r"is a link that cleanplan batch did not write"):
        run(jobs, out, executor="inline", progress=False, stages=FAST)
    assert snapshot(tmp_path) == before
    (out / "j").unlink()
    (out / "j").write_text("a file\n")
    before = snapshot(tmp_path)
    with pytest.raises(InvalidConfig, match=r"is a file that cleanplan batch did not write"):
        run(jobs, out, executor="inline", progress=False, stages=FAST)
    assert snapshot(tmp_path) == before


def test_an_input_inside_another_jobs_folder_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    root = make_project(tmp_path / "p", ["s"])
    out = root / "out"
    jobs = jobs_yaml(root, {"a": ["s"]})
    assert run(jobs, out, executor="inline", progress=False, stages=FAST).exit_code == 0
    jobs.write_text(
        jobs.read_text() + "  - {id: b, pattern: out/a/pattern.json, surfaces: [tables/s.yaml]}\n"
    )
    before = snapshot(root)
    assert cli.main(["batch", str(jobs), "-o", str(out), "--workers", "1"]) == 2
    line = one_error_line(capsys.readouterr()[1])
    assert line.startswith(
        f"cleanplan batch: job 'b', input 'pattern': {out / 'a' / 'pattern.json'}"
    )
    assert f"is inside {out / 'a'}, the output folder of job 'a'" in line
    assert snapshot(root) == before


def test_a_job_folder_with_added_files_is_skipped_when_complete_refused_when_rerun(
    tmp_path: Path,
) -> None:
    root = make_project(tmp_path / "p", ["s"])
    jobs = jobs_yaml(root, {"j": ["s"]})
    out = tmp_path / "out"
    run(jobs, out, executor="inline", progress=False, stages=FAST)
    (out / "j" / "my-notes.txt").write_text("mine\n")
    again = run(jobs, out, executor="inline", progress=False, stages=FAST)
    assert [r.status for r in again.rows] == ["skipped"]
    assert (out / "j" / "my-notes.txt").read_text() == "mine\n"
    (root / "tables" / "s.yaml").write_text(REACHABLE.replace("0.12", "0.11"))  # inputs change
    before = snapshot(out)
    with pytest.raises(InvalidConfig, match=r"job 'j': .* holds my-notes.txt, which cleanplan"):
        run(jobs, out, executor="inline", progress=False, stages=FAST)
    assert snapshot(out) == before
    (out / "j" / "my-notes.txt").unlink()  # the batch's own folder again: replaced
    assert [
        r.status for r in run(jobs, out, executor="inline", progress=False, stages=FAST).rows
    ] == ["ok"]


def test_a_foreign_folder_appearing_during_the_batch_is_left_alone(tmp_path: Path) -> None:
    root = make_project(tmp_path / "p", ["s", "t"])
    jobs = jobs_yaml(root, {"j": ["s"], "k": ["t"]})
    out = tmp_path / "out"

    def plan(pattern, surface, request, plan_path, figure_path):  # another hand, meanwhile
        (out / "k").mkdir(exist_ok=True)
        (out / "k" / "notes.txt").write_text("mine\n")
        return fake_plan(pattern, surface, request, plan_path, figure_path)

    result = run(
        jobs, out, executor="inline", progress=False, stages=Stages(plan=plan, check=fake_check)
    )
    assert result.exit_code == 5
    assert {r.id: r.status for r in result.rows} == {"j": "ok", "k": "invalid"}
    assert "holds notes.txt, which cleanplan batch did not write" in result.rows[1].error
    assert sorted(p.name for p in (out / "k").iterdir()) == ["notes.txt"]
    assert json.loads((out / FAILED_DIR / "k.json").read_text())["status"] == "invalid"
    assert not [p for p in out.iterdir() if p.name.startswith((".tmp-", ".old-"))]


def test_only_the_batchs_own_temporary_folders_are_cleaned(tmp_path: Path) -> None:
    root = make_project(tmp_path / "p", ["s"])
    out = tmp_path / "out"
    (out / ".tmp-j-deadbeef").mkdir(parents=True)  # the batch's: removed
    (out / ".tmp-j-deadbeef" / "pattern.json").write_text("{")
    (out / ".old-j-0badf00d").mkdir()
    (out / ".tmp-cache").mkdir()  # not named as the batch names them: kept
    (out / ".tmp-cache" / "x").write_text("keep\n")
    (out / ".tmp-j-cafecafe" / "sub").mkdir(parents=True)  # holds a folder: kept
    (out / ".lock").write_text("a user's file\n")  # not empty: not the batch's lock
    (out / "unrelated.txt").write_text("keep\n")
    run(jobs_yaml(root, {"j": ["s"]}), out, executor="inline", progress=False, stages=FAST)
    assert sorted(p.name for p in out.iterdir()) == [
        ".lock",
        ".tmp-cache",
        ".tmp-j-cafecafe",
        "j",
        "summary.csv",
        "unrelated.txt",
    ]
    assert (out / ".lock").read_text() == "a user's file\n"


def test_the_lock_file_is_removed_after_a_batch(tmp_path: Path) -> None:
    root = make_project(tmp_path / "p", ["s", "bug"])
    out = tmp_path / "out"
    run(jobs_yaml(root, {"j": ["s"]}), out, executor="inline", progress=False, stages=FAST)
    assert not (out / ".lock").exists()
    jobs = jobs_yaml(root, {"j": ["s"], "b": ["bug"]})
    assert run(jobs, out, executor="inline", progress=False, stages=FAST).exit_code == 5
    assert not (out / ".lock").exists()


@pytest.mark.parametrize("damage", ["truncate", "delete", "edit"])
def test_a_job_folder_with_altered_outputs_is_not_complete(tmp_path: Path, damage: str) -> None:
    root = make_project(tmp_path / "p", ["s"])
    jobs = jobs_yaml(root, {"j": ["s"]})
    out = tmp_path / "out"
    run(jobs, out, executor="inline", progress=False, stages=FAST)
    good = (out / "j" / "s.plan.json").read_bytes()
    target = out / "j" / "s.plan.json"
    if damage == "truncate":
        target.write_bytes(good[: len(good) // 2])
    elif damage == "delete":
        target.unlink()
    else:
        target.write_bytes(good.replace(b"sponge", b"spunge"))
    result = run(jobs, out, executor="inline", progress=False, stages=FAST)
    assert [r.status for r in result.rows] == ["ok"]  # run again, not skipped
    assert target.read_bytes() == good


def _self_interrupting_plan(pattern, surface, request, plan_path, figure_path):
    """A plan stage that sends SIGINT to its own process, as a Ctrl-C reaches every worker."""
    import signal
    import time

    os.kill(os.getpid(), signal.SIGINT)
    time.sleep(0.05)
    return fake_plan(pattern, surface, request, plan_path, figure_path)


def test_pool_workers_ignore_sigint(tmp_path: Path) -> None:
    from planner.batch import LocalPool

    root = make_project(tmp_path / "p", ["s", "t"])
    stages = Stages(plan=_self_interrupting_plan, check=fake_check)
    result = run(
        jobs_yaml(root, {"j": ["s"], "k": ["t"]}),
        tmp_path / "out",
        executor=LocalPool(2),
        progress=False,
        stages=stages,
    )
    assert [(r.status, r.error) for r in result.rows] == [("ok", ""), ("ok", "")]


def test_an_input_or_a_file_named_like_the_summary_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    """-o . in a project folder: a demo called summary.csv, or a user's summary.csv."""
    root = make_project(tmp_path / "p", ["s"], demo=True)
    (root / "sponge.csv").rename(root / "summary.csv")
    jobs = root / "jobs.yaml"
    jobs.write_text(
        "jobs:\n  - {id: j, demo: summary.csv, training_surface: training.yaml,"
        " surfaces: [tables/s.yaml]}\n"
    )
    before = snapshot(root)
    assert cli.main(["batch", str(jobs), "-o", str(root), "--workers", "1"]) == 2
    line = one_error_line(capsys.readouterr()[1])
    assert f"job 'j', input 'demo': {root / 'summary.csv'} is {root / 'summary.csv'}" in line
    assert snapshot(root) == before
    out = tmp_path / "out"
    out.mkdir()
    (out / "summary.csv").write_text("name,score\nme,1\n")
    jobs = jobs_yaml(root, {"j": ["s"]})
    before = snapshot(out)
    assert cli.main(["batch", str(jobs), "-o", str(out), "--workers", "1"]) == 2
    line = one_error_line(capsys.readouterr()[1])
    assert line == (
        f"cleanplan batch: {out / 'summary.csv'} is not a summary that cleanplan batch wrote, "
        "and the batch's summary would replace it; move it away or choose another -o"
    )
    assert snapshot(out) == before
    (out / "summary.csv").unlink()  # the batch's own summary is rewritten as ever
    run(jobs, out, executor="inline", progress=False, stages=FAST)
    assert run(jobs, out, executor="inline", progress=False, stages=FAST).rows[0].status == (
        "skipped"
    )


def test_a_full_disk_leaves_no_half_written_job_folder(tmp_path: Path, monkeypatch, capsys) -> None:
    """ENOSPC while a job's outputs are written: its temporary folder is removed, the job
    finished before stays, and the message says so (before: '(nothing written)', with a
    truncated .tmp-<id>-<hex>/ left behind)."""
    import errno

    from planner.batch import folder

    root = make_project(tmp_path / "p", ["s", "t"])
    out = tmp_path / "out"
    written = []
    real = folder._write_synced

    def full_after_first_job(path: Path, data: bytes) -> None:
        if written and path.parent.name.startswith(".tmp-b-"):
            raise OSError(errno.ENOSPC, "No space left on device")
        real(path, data)
        if path.name == folder.MANIFEST:
            written.append(path)

    monkeypatch.setattr(folder, "_write_synced", full_after_first_job)
    jobs = jobs_yaml(root, {"a": ["s"], "b": ["t"]})
    assert cli.main(["batch", str(jobs), "-o", str(out), "--workers", "1"]) == 2
    last = capsys.readouterr().err.strip().splitlines()[-1]
    assert "Traceback" not in last and "No space left on device" in last
    assert last.endswith(f"({cli.BATCH_LEFT})")
    assert sorted(p.name for p in out.iterdir()) == ["a", "summary.csv"]
