"""A job's output folder: complete or absent.

:func:`commit` builds ``OUTDIR/.tmp-<id>-<random>/``, writes the outputs, then, last, the
manifest ``job.json`` (inputs with their hashes, the content hash, options, outputs with
their hashes, plan summary, stage timings, worker), syncs them to disk and renames the
folder to ``OUTDIR/<id>``. A rename is atomic, so a batch killed at any moment leaves
either the whole folder or none (a stray ``.tmp-*`` is removed by the next run). A
failed job gets ``OUTDIR/.failed/<id>.json`` instead, and no folder.

An existing ``OUTDIR/<id>`` is replaced (or, when the job now fails, removed) only when the
batch wrote it (:func:`~planner.batch.resume.is_batch_folder`); the driver refuses a
batch with any other such folder before it starts, and should one appear while the batch
runs, it is left as it is and the job is recorded as failed (``invalid``).
"""

from __future__ import annotations

import dataclasses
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
    foreign_entries,
    is_batch_folder,
    write_failed,
)
from .runner import STATUS_EXIT, JobOutcome, JobTask

__all__ = ["commit", "failed_record", "foreign_folder_message", "manifest"]


def foreign_folder_message(folder: Path, job_id: str) -> str:
    """Why ``folder`` (``OUTDIR/<job_id>``) is not replaced: one line."""
    if folder.is_symlink() or not folder.is_dir():
        kind = "a link" if folder.is_symlink() else "a file"
        what = (
            f"is {kind} that cleanplan batch did not write, and the job's outputs would replace it"
        )
    else:
        what = "is a folder that cleanplan batch did not write"
        try:
            names = foreign_entries(folder, job_id)
        except OSError as exc:
            names = []
            what = f"cannot be read ({exc.strerror or type(exc).__name__})"
        if names:
            more = f" and {len(names) - 3} more" if len(names) > 3 else ""
            what = (
                f"holds {', '.join(names[:3])}{more}, which cleanplan batch did not write, and "
                "the job's outputs would replace the folder"
            )
    return f"job {job_id!r}: {folder} {what}; move it away or choose another -o"


def commit(outdir: Path, task: JobTask, outcome: JobOutcome) -> JobOutcome:
    """Record ``outcome`` in ``outdir``: the job folder (atomically) or the failed record.

    Returns:
        The outcome recorded: ``outcome``, or an ``invalid`` one when ``OUTDIR/<id>`` is
        not the batch's own (it is then left untouched).
    """
    outdir = Path(outdir)
    job_id = task.job.id
    final = outdir / job_id
    present = final.exists() or final.is_symlink()
    if present and not is_batch_folder(final, job_id):
        if outcome.status == "ok":
            outcome = dataclasses.replace(
                outcome,
                status="invalid",
                exit_code=STATUS_EXIT["invalid"],
                error=foreign_folder_message(final, job_id),
                files={},
                summary={},
                surfaces=[],
            )
        write_failed(outdir, job_id, failed_record(task, outcome))
        return outcome
    if outcome.status != "ok":
        write_failed(outdir, job_id, failed_record(task, outcome))
        if present:  # a folder from other inputs: it no longer matches the job
            _retire(final, outdir, job_id)
        return outcome
    tmp = outdir / f"{TMP_PREFIX}{job_id}-{secrets.token_hex(4)}"
    tmp.mkdir()
    try:
        for name, data in outcome.files.items():
            _write_synced(tmp / name, data)
        _write_synced(
            tmp / MANIFEST,
            (json.dumps(manifest(task, outcome), indent=2, sort_keys=True) + "\n").encode(),
        )
        _fsync_dir(tmp)
    except BaseException:  # a full disk, an interrupt: no half-written job folder is left
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    if present:
        _retire(final, outdir, job_id)
    os.rename(tmp, final)
    _fsync_dir(outdir)
    clear_failed(outdir, job_id)
    return outcome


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
