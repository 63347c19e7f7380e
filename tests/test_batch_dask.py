"""The same batch on a Dask LocalCluster (loopback) and on the local pool: same bytes."""

from __future__ import annotations

import os
from pathlib import Path

import distributed  # noqa: E402  (in the test extras: a missing install must fail, not skip)
import pytest

from planner.batch import DaskCluster, LocalPool, run
from test_batch_fakes import FAST, jobs_yaml, make_project

#: Files that record who ran a job and how long it took, so differ between runs (and
#: the failed-job records in .failed/, for the same reason).
RUN_RECORDS = {"job.json", "summary.csv"}


def outputs(out: Path) -> dict[str, bytes]:
    return {
        str(p.relative_to(out)): p.read_bytes()
        for p in sorted(out.rglob("*"))
        if p.is_file()
        and p.name not in RUN_RECORDS
        and not any(part.startswith(".") for part in p.relative_to(out).parts)
    }


@pytest.fixture(scope="module")
def client():
    # Dask's worker processes are spawned; they import the fake stages from this folder.
    saved = os.environ.get("PYTHONPATH")
    os.environ["PYTHONPATH"] = os.pathsep.join([str(Path(__file__).parent), saved or ""])
    cluster = distributed.LocalCluster(
        n_workers=2,
        processes=True,
        threads_per_worker=1,
        host="127.0.0.1",
        dashboard_address=None,
        protocol="tcp",
    )
    c = distributed.Client(cluster)
    try:
        yield c
    finally:
        c.close()
        cluster.close()
        if saved is None:
            os.environ.pop("PYTHONPATH", None)
        else:
            os.environ["PYTHONPATH"] = saved


def test_dask_gives_the_local_pool_bytes_and_resumes(tmp_path: Path, client) -> None:
    stems = ["t1", "t2", "t3", "reject", "t4"]
    root = make_project(tmp_path / "p", stems, demo=True)
    jobs = jobs_yaml(root, {f"j-{s}": [s] for s in stems})
    jobs.write_text(
        jobs.read_text() + "  - {id: from-demo, demo: sponge.csv, training_surface: training.yaml,"
        " surfaces: [tables/t1.yaml]}\n"
    )
    local = run(jobs, tmp_path / "local", executor=LocalPool(2), progress=False, stages=FAST)
    address = client.scheduler.address
    assert address.startswith("tcp://127.0.0.1:")
    dask = run(jobs, tmp_path / "dask", scheduler=address, progress=False, stages=FAST)
    assert dask.exit_code == local.exit_code == 5
    assert [(r.id, r.status, r.duration_s) for r in dask.rows] == [
        (r.id, r.status, r.duration_s) for r in local.rows
    ]
    workers = {r.worker for r in dask.rows if r.status == "ok"}
    assert workers <= set(client.scheduler_info()["workers"])
    files = outputs(tmp_path / "dask")
    assert len(files) == 5 * 4 and "from-demo/pattern.json" in files
    assert files == outputs(tmp_path / "local")
    again = run(jobs, tmp_path / "dask", executor=DaskCluster(client), progress=False, stages=FAST)
    assert [r.status for r in again.rows] == [
        "skipped",
        "skipped",
        "skipped",
        "rejected",
        "skipped",
        "skipped",
    ]


def test_real_pipeline_same_bytes_on_dask_and_local(tmp_path: Path, client) -> None:
    root = make_project(tmp_path / "p", ["small"], demo=True)
    jobs = root / "jobs.yaml"
    jobs.write_text(
        "jobs:\n  - {id: real, demo: sponge.csv, training_surface: training.yaml,"
        " surfaces: [tables/small.yaml], tool: sponge}\n"
    )
    local = run(jobs, tmp_path / "local", executor=LocalPool(1), progress=False)
    dask = run(jobs, tmp_path / "dask", scheduler=client.scheduler.address, progress=False)
    assert [r.status for r in local.rows] == [r.status for r in dask.rows] == ["ok"]
    files = outputs(tmp_path / "dask")
    assert sorted(files) == [
        f"real/{n}"
        for n in ("pattern.json", "small.check.json", "small.path.csv", "small.plan.json")
    ]
    assert files == outputs(tmp_path / "local")
