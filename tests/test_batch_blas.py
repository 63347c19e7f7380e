"""The local pool's workers run BLAS on one thread, as Dask's nannies start theirs, and
the submitting process keeps its own BLAS threads; planning, the check and the reach map
run on one BLAS thread and give the caller's back."""

from __future__ import annotations

import importlib
import json
import os
from pathlib import Path

import numpy as np
import pytest

from planner import check, pipeline
from planner.batch import LocalPool, Stages, run
from planner.reach import grid
from planner.threads import SINGLE_THREAD_ENVIRON, blas_threads, limit_blas_threads
from test_batch_fakes import fake_check, fake_plan, jobs_yaml, make_project


def threads_plan(pattern, surface, request, plan_path, figure_path):
    """The fake plan, whose plan file records the worker's BLAS threads and variables."""
    summary = fake_plan(pattern, surface, request, plan_path, figure_path)
    np.dot(np.ones((64, 64)), np.ones((64, 64)))  # BLAS in use in this worker
    record = {
        "blas": blas_threads(),
        "environ": {key: os.environ.get(key) for key in SINGLE_THREAD_ENVIRON},
    }
    Path(plan_path).write_text(json.dumps(record) + "\n")
    return summary


@pytest.fixture
def two_blas_threads(monkeypatch):
    """This process's OpenBLAS on 2 threads (the default on 2 cores), restored after."""
    before = blas_threads()
    if not before:
        pytest.skip("no BLAS library that threadpoolctl can set is loaded in this process")
    for key in SINGLE_THREAD_ENVIRON:  # limit_blas_threads sets them: restore them after
        monkeypatch.setenv(key, os.environ.get(key, ""))
        if key not in os.environ or not os.environ[key]:
            monkeypatch.delenv(key)
    limit_blas_threads(2)
    try:
        yield
    finally:
        limit_blas_threads(max(before.values()))


def test_local_pool_workers_run_one_blas_thread(tmp_path: Path, two_blas_threads) -> None:
    root = make_project(tmp_path / "p", ["t1", "t2"])
    jobs = jobs_yaml(root, {"a": ["t1"], "b": ["t2"]})
    parent = blas_threads()
    assert set(parent.values()) == {2}
    stages = Stages(plan=threads_plan, check=fake_check)
    result = run(jobs, tmp_path / "out", executor=LocalPool(2), progress=False, stages=stages)
    assert result.exit_code == 0
    for job, stem in (("a", "t1"), ("b", "t2")):
        record = json.loads((tmp_path / "out" / job / f"{stem}.plan.json").read_text())
        # every OpenBLAS the parent has (numpy's, scipy's) runs one thread in the worker
        assert record["blas"] == dict.fromkeys(parent, 1)
        assert record["environ"] == SINGLE_THREAD_ENVIRON
    assert blas_threads() == parent  # the submitting process is left as it was


class _Seen(Exception):
    """Raised by a probe once it has recorded the BLAS threads it ran on."""


@pytest.mark.parametrize(
    "module, probe, call",
    [
        (
            "planner.pipeline",
            "get_robot",
            lambda: pipeline.plan_path(None, None, None),  # type: ignore[arg-type]
        ),
        ("planner.check", "read_json", lambda: check.check_plan("plan.json")),
        (
            "planner.reach.grid",
            "surface_grid",
            lambda: grid.reach_map(None, None, None),  # type: ignore[arg-type]
        ),
    ],
    ids=["plan_path", "check_plan", "reach_map"],
)
def test_planning_checking_and_reach_run_on_one_blas_thread(
    monkeypatch, two_blas_threads, module, probe, call
) -> None:
    """On a busy machine a second BLAS thread made the dense plan's timing take twice as
    long (1.05 s against 0.5 s, the same bytes); the caller's threads come back after."""
    seen: list[dict[str, int]] = []

    def record(*args, **kwargs):
        seen.append(blas_threads())
        raise _Seen

    monkeypatch.setattr(importlib.import_module(module), probe, record)
    before = blas_threads()
    with pytest.raises(_Seen):
        call()
    assert seen == [dict.fromkeys(before, 1)]
    assert blas_threads() == before


def test_one_blas_thread_in_other_threads_leaves_the_setting(two_blas_threads) -> None:
    """Blocks in two threads, the first to enter leaving first: with each saving what it
    found, the caller was left at one BLAS thread for good. Outside the main thread a
    block now changes nothing (OpenBLAS's count is not set reliably from there)."""
    import threading

    from planner.threads import one_blas_thread

    before = blas_threads()
    a_in, b_in, a_out = (threading.Event() for _ in range(3))
    inside: list[dict[str, int]] = []

    def first() -> None:
        with one_blas_thread():
            a_in.set()
            b_in.wait(10)
        a_out.set()

    def second() -> None:
        with one_blas_thread():
            b_in.set()
            a_out.wait(10)
            inside.append(blas_threads())

    ta, tb = threading.Thread(target=first), threading.Thread(target=second)
    ta.start()
    a_in.wait(10)
    tb.start()
    ta.join(10)
    tb.join(10)
    assert inside == [before]
    assert blas_threads() == before
    with one_blas_thread():  # the main thread's block still limits
        assert blas_threads() == dict.fromkeys(before, 1)
    assert blas_threads() == before
