"""The local pool's workers run BLAS on one thread, as Dask's nannies start theirs, and
the submitting process keeps its own BLAS threads."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

from planner.batch import LocalPool, Stages, run
from planner.batch.threads import SINGLE_THREAD_ENVIRON, blas_threads, limit_blas_threads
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
