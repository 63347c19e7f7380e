"""A job's output folder: complete or absent.

:func:`commit` builds ``OUTDIR/.tmp-<id>-<random>/``, writes the outputs, then, last, the
manifest ``job.json`` (inputs with their hashes, the content hash, options, outputs with
their hashes, plan summary, stage timings, worker), syncs them to disk and renames the
folder to ``OUTDIR/<id>``. A rename is atomic, so a batch killed at any moment leaves
either the whole folder or none (a stray ``.tmp-*`` is removed by the next run). A
failed job gets ``OUTDIR/.failed/<id>.json`` instead, and no folder.
"""

from __future__ import annotations

import hashlib
import json
import os
import secrets
import shutil
from pathlib import Path
from typing import Any

from .resume import (
    MANIFEST,
    MANIFEST_FORMAT,
    OLD_PREFIX,
    TMP_PREFIX,
    cleanplan_version,
    clear_failed,
    write_failed,
)
from .runner import JobOutcome, JobTask

__all__ = ["commit", "failed_record", "manifest"]


def commit(outdir: Path, task: JobTask, outcome: JobOutcome) -> None:
    """Record ``outcome`` in ``outdir``: the job folder (atomically) or the failed record."""
    outdir = Path(outdir)
    job_id = task.job.id
    final = outdir / job_id
    if outcome.status != "ok":
        write_failed(outdir, job_id, failed_record(task, outcome))
        if final.exists():  # a folder from other inputs: it no longer matches the job
            _retire(final, outdir, job_id)
        return
    tmp = outdir / f"{TMP_PREFIX}{job_id}-{secrets.token_hex(4)}"
    tmp.mkdir()
    for name, data in outcome.files.items():
        _write_synced(tmp / name, data)
    _write_synced(
        tmp / MANIFEST,
        (json.dumps(manifest(task, outcome), indent=2, sort_keys=True) + "\n").encode(),
    )
    _fsync_dir(tmp)
    if final.exists():
        _retire(final, outdir, job_id)
    os.rename(tmp, final)
    _fsync_dir(outdir)
    clear_failed(outdir, job_id)


def _retire(folder: Path, outdir: Path, job_id: str) -> None:
    old = outdir / f"{OLD_PREFIX}{job_id}-{secrets.token_hex(4)}"
    os.rename(folder, old)
    shutil.rmtree(old, ignore_errors=True)


def _write_synced(path: Path, data: bytes) -> None:
    with open(path, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _inputs_doc(task: JobTask) -> dict[str, Any]:
    return {r: {"path": str(f.path), "sha256": f.sha256} for r, f in sorted(task.inputs.items())}


def manifest(task: JobTask, outcome: JobOutcome) -> dict[str, Any]:
    """The ``job.json`` of a finished job."""
    return {
        "format": MANIFEST_FORMAT,
        "id": task.job.id,
        "status": outcome.status,
        "hash": task.hash,
        "cleanplan_version": cleanplan_version(),
        "inputs": _inputs_doc(task),
        "options": task.job.options(),
        "outputs": {n: hashlib.sha256(d).hexdigest() for n, d in sorted(outcome.files.items())},
        "summary": outcome.summary,
        "surfaces": outcome.surfaces,
        "timings": outcome.timings,
        "wall_time": outcome.wall_time,
        "worker": outcome.worker,
    }


def failed_record(task: JobTask, outcome: JobOutcome) -> dict[str, Any]:
    """The ``.failed/<id>.json`` of a failed job."""
    return {
        "format": MANIFEST_FORMAT,
        "id": task.job.id,
        "status": outcome.status,
        "exit_code": outcome.exit_code,
        "error": outcome.error,
        "hash": task.hash,
        "inputs": _inputs_doc(task),
        "options": task.job.options(),
        "wall_time": outcome.wall_time,
        "worker": outcome.worker,
        "detail": outcome.detail,
    }
