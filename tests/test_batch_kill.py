"""Killing a batch at any moment loses nothing that finished; a rerun runs only the rest."""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from planner.batch import run
from test_batch_fakes import FAST, jobs_yaml, make_project

#: Jobs in the killed batch.
N_JOBS = 8
#: Finished jobs to wait for before the kill.
KILL_AFTER = 3
#: Longest wait for them [s].
TIMEOUT = 60.0

SCRIPT = """
import sys
from planner.batch import LocalPool, run
from test_batch_fakes import FAST
run(sys.argv[1], sys.argv[2], executor=LocalPool(2), progress=False, stages=FAST)
"""


def _finished(out: Path) -> set[str]:
    try:
        with open(out / "summary.csv", newline="") as fh:
            return {r["id"] for r in csv.DictReader(fh) if r["status"] == "ok"}
    except FileNotFoundError:
        return set()


def _wait_group_gone(pgid: int, timeout: float = 10.0) -> None:
    """Until no process of the group ``pgid`` is left (SIGKILL reaches each member on its
    own schedule)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            os.killpg(pgid, 0)
        except ProcessLookupError:
            return
        time.sleep(0.02)


def test_sigkill_mid_run_then_rerun_runs_only_the_missing_jobs(tmp_path: Path, monkeypatch) -> None:
    stems = [f"slow{k}" for k in range(N_JOBS)]
    root = make_project(tmp_path / "p", stems)
    jobs = jobs_yaml(root, {f"j{k}": [s] for k, s in enumerate(stems)})
    out = tmp_path / "out"
    env = dict(os.environ, CLEANPLAN_TEST_SLOW="0.4")
    env["PYTHONPATH"] = os.pathsep.join([str(Path(__file__).parent), env.get("PYTHONPATH", "")])
    proc = subprocess.Popen(
        [sys.executable, "-c", SCRIPT, str(jobs), str(out)], env=env, start_new_session=True
    )
    try:
        deadline = time.monotonic() + TIMEOUT
        while len(_finished(out)) < KILL_AFTER and time.monotonic() < deadline:
            assert proc.poll() is None, "the batch ended before it could be killed"
            time.sleep(0.02)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the batch and its pool workers
        proc.wait()
        _wait_group_gone(proc.pid)  # a worker may outlive the batch by a moment
    reported = _finished(out)
    assert KILL_AFTER <= len(reported) < N_JOBS
    # a job folder under its temporary name (.tmp-<id>-...) may hold its job.json: the
    # kill can land between writing it and the rename; the rerun must clear it
    complete = {
        p.name
        for p in out.iterdir()
        if p.is_dir() and not p.name.startswith(".") and (p / "job.json").exists()
    }
    partial = {
        p.name for p in out.iterdir() if p.is_dir() and not p.name.startswith(".")
    } - complete
    assert not partial  # a job folder is complete or absent
    assert reported <= complete  # every reported job kept its folder

    monkeypatch.setenv("CLEANPLAN_TEST_SLOW", "0")
    result = run(jobs, out, executor="inline", progress=False, stages=FAST)
    status = {r.id: r.status for r in result.rows}
    assert {i for i, s in status.items() if s == "skipped"} == complete
    assert {i for i, s in status.items() if s == "ok"} == {
        f"j{k}" for k in range(N_JOBS)
    } - complete
    assert not [p for p in out.iterdir() if p.name.startswith(".tmp-")]


# ------------------------------------------------------------------------------- SIGINT
#: ``cleanplan batch`` with the fast stages, no progress lines (stderr is only the
#: interrupt's line) and two workers.
CLI_SCRIPT = """
import sys
import planner.batch.driver as driver
from planner import cli
from test_batch_fakes import FAST
real_run = driver.run
driver.run = lambda *a, **k: real_run(*a, **dict(k, progress=False), stages=FAST)
sys.exit(cli.main(["batch", sys.argv[1], "-o", sys.argv[2], "--workers", "2"]))
"""
#: Sleep of a ``slow*`` job in the interrupted batches [s]: far longer than the test waits.
LONG_JOB = "60"
#: Longest time an interrupted batch may take to exit [s] (well under LONG_JOB).
EXIT_WITHIN = 15.0


def _group(pgid: int) -> list[int]:
    """The live (not zombie) processes of the group ``pgid`` (Linux /proc)."""
    pids = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except (OSError, IndexError):
            continue
        if int(fields[2]) == pgid and fields[0] != "Z":
            pids.append(int(stat.parent.name))
    return pids


def _start_batch(jobs: Path, out: Path, *, stdout, stderr, **env_vars: str) -> subprocess.Popen:
    """``cleanplan batch`` (:data:`CLI_SCRIPT`: two workers, jobs of :data:`LONG_JOB` s) in
    a process group of its own, with ``env_vars`` set."""
    env = dict(os.environ, CLEANPLAN_TEST_SLOW=LONG_JOB, **env_vars)
    env["PYTHONPATH"] = os.pathsep.join([str(Path(__file__).parent), env.get("PYTHONPATH", "")])
    return subprocess.Popen(
        [sys.executable, "-c", CLI_SCRIPT, str(jobs), str(out)],
        env=env,
        start_new_session=True,
        stdout=stdout,
        stderr=stderr,
        text=True,
    )


def _interrupt(
    jobs: Path, out: Path, ready, sig: int = signal.SIGINT, group: bool = True
) -> tuple[int, str, str]:
    """Start the batch in its own process group, wait until ``ready(pgid)``, send ``sig``
    to the whole group (as Ctrl-C does) or, with ``group=False``, to the batch's process
    alone (as ``timeout`` does), and return its exit code, stdout and stderr. The jobs'
    temporary folders (a private TMPDIR beside ``out``) must all be gone afterwards: a
    worker stopped by the parent unwinds, so the running job's ``finally`` removes its."""
    tmpdir = out.parent / "tmpdir"
    tmpdir.mkdir()
    proc = _start_batch(
        jobs, out, TMPDIR=str(tmpdir), stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    try:
        deadline = time.monotonic() + TIMEOUT
        while not ready(proc.pid):
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "the batch never got ready to be interrupted"
            time.sleep(0.05)
        time.sleep(0.3)
        if group:
            os.killpg(proc.pid, sig)
        else:
            os.kill(proc.pid, sig)
        start = time.monotonic()
        stdout, stderr = proc.communicate(timeout=EXIT_WITHIN)  # TimeoutExpired: a hang
        assert time.monotonic() - start < EXIT_WITHIN
        deadline = time.monotonic() + 5.0
        while _group(proc.pid) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not _group(proc.pid), "a worker outlived the interrupted batch"
        assert list(tmpdir.iterdir()) == [], "a stopped job left its temporary folder"
        return proc.returncode, stdout, stderr
    finally:
        if proc.poll() is None or _group(proc.pid):
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def _assert_interrupted(code: int, stderr: str, out: Path, sig: int = signal.SIGINT) -> None:
    assert code == (130 if sig == signal.SIGINT else 128 + signal.SIGTERM)
    assert "Traceback" not in stderr and "KeyboardInterrupt" not in stderr
    word = "interrupted" if sig == signal.SIGINT else "terminated"
    assert stderr.splitlines() == [f"cleanplan batch: {word}"]
    assert not (out / ".lock").exists()
    assert (out / "keep.txt").read_text() == "unrelated\n"


@pytest.mark.parametrize(
    "sig, group",
    [(signal.SIGINT, True), (signal.SIGTERM, True), (signal.SIGTERM, False)],
    ids=["sigint", "sigterm-group", "sigterm-batch-alone"],
)
def test_a_stop_with_an_idle_worker_a_running_job_and_a_pending_one(
    tmp_path: Path, monkeypatch, sig, group
) -> None:
    """One job done (its worker idle), one running for a minute, one queued: Ctrl-C, or a
    scheduler's SIGTERM to the whole group or to the batch alone (``timeout``), stops them
    now; the finished job stays in the folder and in summary.csv, and a rerun runs the
    rest. Before, a SIGTERM killed the batch at once and left ``.lock``."""
    root = make_project(tmp_path / "p", ["quick", "slow", "slow2"])
    jobs = jobs_yaml(root, {"quick": ["quick"], "slow": ["slow"], "slow2": ["slow2"]})
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("unrelated\n")
    code, stdout, stderr = _interrupt(
        jobs, out, lambda pgid: _finished(out) == {"quick"}, sig, group
    )
    _assert_interrupted(code, stderr, out, sig)
    assert sorted(p.name for p in out.iterdir() if not p.name.startswith(".")) == [
        "keep.txt",
        "quick",
        "summary.csv",
    ]
    assert _finished(out) == {"quick"}
    monkeypatch.setenv("CLEANPLAN_TEST_SLOW", "0")
    result = run(jobs, out, executor="inline", progress=False, stages=FAST)
    assert {r.id: r.status for r in result.rows} == {
        "quick": "skipped",
        "slow": "ok",
        "slow2": "ok",
    }


def test_sigint_with_busy_workers_and_pending_jobs(tmp_path: Path) -> None:
    """Both workers running minute-long jobs, two more queued: nothing finishes, nothing
    hangs, no folder appears, and a rerun starts from scratch."""
    stems = [f"slow{k}" for k in range(4)]
    root = make_project(tmp_path / "p", stems)
    jobs = jobs_yaml(root, {s: [s] for s in stems})
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("unrelated\n")
    code, stdout, stderr = _interrupt(jobs, out, lambda pgid: len(_group(pgid)) >= 3)
    _assert_interrupted(code, stderr, out)
    assert sorted(p.name for p in out.iterdir()) == ["keep.txt", "summary.csv"]


#: The batch of CLI_SCRIPT whose pool workers stop their whole group as they start,
#: while the signals the parent blocked for the fork are still blocked in them.
RACE_SCRIPT = (
    """
import os, signal, sys
import planner.batch.executors as executors
start = executors._init_worker
def stopping(robots):
    os.killpg(0, signal.SIGTERM)
    start(robots)
executors._init_worker = stopping
"""
    + CLI_SCRIPT
)


def test_a_sigterm_while_the_workers_start_prints_one_line(tmp_path: Path) -> None:
    """A group SIGTERM pending in a worker when its initializer unblocks it raised
    SystemExit there, and the pool logged a traceback per worker before the batch's line."""
    root = make_project(tmp_path / "p", ["slow0", "slow1"])
    jobs = jobs_yaml(root, {"a": ["slow0"], "b": ["slow1"]})
    env = dict(os.environ, CLEANPLAN_TEST_SLOW=LONG_JOB)
    env["PYTHONPATH"] = os.pathsep.join([str(Path(__file__).parent), env.get("PYTHONPATH", "")])
    done = subprocess.run(
        [sys.executable, "-c", RACE_SCRIPT, str(jobs), str(tmp_path / "out")],
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
        start_new_session=True,
    )
    assert done.returncode == 128 + signal.SIGTERM, done.stderr
    assert done.stderr.splitlines() == ["cleanplan batch: terminated"], done.stderr
    assert not (tmp_path / "out" / ".lock").exists()


SIGTERM_TWICE = """
import os, signal, time
from planner.batch.executors import _on_sigterm
signal.signal(signal.SIGTERM, _on_sigterm)
try:
    os.kill(os.getpid(), signal.SIGTERM)
    time.sleep(5)
except SystemExit as stop:
    try:  # the job's cleanup; the pool's thread terminates the worker a second time
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(0.2)
        print("cleaned up", stop.code)
    except SystemExit:
        print("cleanup interrupted")
"""


def test_a_second_sigterm_does_not_interrupt_a_stopping_jobs_cleanup() -> None:
    """The pool terminates its workers again once it sees one gone (a broken pool): that
    second SIGTERM must not cut short the ``finally`` that removes the job's folder."""
    env = dict(os.environ)
    done = subprocess.run(
        [sys.executable, "-c", SIGTERM_TWICE], env=env, capture_output=True, text=True, timeout=30
    )
    assert done.stdout.split() == ["cleaned", "up", str(128 + signal.SIGTERM)], done.stderr


def test_workers_exit_when_the_batch_itself_is_killed(tmp_path: Path) -> None:
    """SIGKILL of the batch process alone (a CI timeout, the OOM killer): its workers
    exit by themselves (``executors._watch_parent``), releasing the output folder's
    lock. Before, a worker blocked writing its result into a pipe nobody read held the
    lock for ever, and every rerun was refused: "another batch is writing this folder"
    (found by a review)."""
    stems = [f"slow{k}" for k in range(4)]
    root = make_project(tmp_path / "p", stems)
    jobs = jobs_yaml(root, {f"j{k}": [s] for k, s in enumerate(stems)})
    out = tmp_path / "out"
    proc = _start_batch(jobs, out, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + TIMEOUT
        while len(_group(proc.pid)) < 3 and time.monotonic() < deadline:  # batch + 2 workers
            assert proc.poll() is None, "the batch ended before it could be killed"
            time.sleep(0.05)
        time.sleep(1.0)  # the workers in their jobs
        workers = [p for p in _group(proc.pid) if p != proc.pid]
        assert len(workers) == 2
        os.kill(proc.pid, signal.SIGKILL)  # the batch alone
        proc.wait()
        deadline = time.monotonic() + EXIT_WITHIN
        while _group(proc.pid) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not _group(proc.pid), "a worker outlived its batch"
    finally:
        if _group(proc.pid):
            os.killpg(proc.pid, signal.SIGKILL)
    result = run(jobs, out, executor="inline", progress=False, stages=FAST)  # not refused
    assert {r.status for r in result.rows} == {"ok"}
