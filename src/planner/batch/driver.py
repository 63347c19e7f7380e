"""``cleanplan batch``: run every job of a jobs file, resumably, in parallel.

1. The whole jobs file is validated first (:mod:`planner.batch.jobs`); a bad file
   raises :class:`~planner.batch.jobs.JobsFileError` (exit 2) before any work starts.
2. Jobs whose folder is complete with the same content hash are skipped
   (:mod:`planner.batch.resume`); jobs that failed with the same hash keep their failure
   unless ``retry_failed``.
3. The others run on an executor (:mod:`planner.batch.executors`); each outcome is
   committed as soon as it arrives (:func:`planner.batch.folder.commit`) and
   ``summary.csv`` is rewritten, so killing the batch loses nothing that finished.

Before any work (exit 2, nothing written), the batch refuses any input that is or lies
inside what it writes (a job's output folder, ``summary.csv``, ``.failed/``), an
``OUTDIR/summary.csv`` it did not write, and an ``OUTDIR/<id>`` of a job to run that it
did not write (:func:`~planner.batch.resume.is_batch_folder`: a user's folder, or a job
folder with files added, would be replaced). A complete job's folder is skipped untouched.

Only one batch may write an OUTDIR at a time (an advisory lock on ``OUTDIR/.lock``, removed
when the batch ends, interrupted or not).
"""

from __future__ import annotations

import fcntl
import os
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

from ..errors import InvalidConfig
from .executors import BatchExecutor, make_executor
from .folder import commit, foreign_folder_message
from .jobs import Job, jobs_from
from .progress import Progress
from .resume import (
    FAILED_DIR,
    clean_stale,
    is_batch_folder,
    job_hash,
    read_complete,
    read_failed,
    read_inputs,
)
from .runner import STATUS_EXIT, JobOutcome, JobTask
from .stages import DEFAULT_STAGES, Stages
from .summary import SUMMARY_FILE, JobRow, summary_csv, summary_table, write_summary

__all__ = ["EXIT_ALL_OK", "EXIT_SOME_FAILED", "BatchResult", "run", "run_cli"]

#: Exit code when every job ended ok (or was already done).
EXIT_ALL_OK = 0
#: Exit code when the batch finished but some jobs failed (docs/formats.md, "Exit codes").
EXIT_SOME_FAILED = 5
#: Advisory lock file inside OUTDIR.
LOCK_FILE = ".lock"


@dataclass(frozen=True)
class BatchResult:
    """The outcome of a batch.

    Attributes:
        rows: one row per job, in the jobs file's order.
        exit_code: 0 when every job is ok or skipped, 5 when some failed.
    """

    rows: list[JobRow]
    exit_code: int

    @property
    def failed(self) -> list[JobRow]:
        """The rows of the jobs that failed."""
        return [r for r in self.rows if r.failed]


def _row(outcome: JobOutcome) -> JobRow:
    s = outcome.summary
    return JobRow(
        id=outcome.id,
        status=outcome.status,
        exit_code=outcome.exit_code,
        error=outcome.error,
        duration_s=s.get("duration"),
        coverage=s.get("coverage"),
        waypoints=None if s.get("waypoints") is None else int(s["waypoints"]),
        planning_time_s=s.get("planning_time"),
        wall_time_s=outcome.wall_time or None,
        worker=outcome.worker,
    )


def _skipped_row(job: Job, manifest: Mapping[str, Any]) -> JobRow:
    s = manifest.get("summary") or {}
    return JobRow(
        id=job.id,
        status="skipped",
        exit_code=0,
        duration_s=s.get("duration"),
        coverage=s.get("coverage"),
        waypoints=s.get("waypoints"),
        planning_time_s=s.get("planning_time"),
        wall_time_s=manifest.get("wall_time"),
        worker=str(manifest.get("worker", "")),
    )


def _kept_failure_row(job: Job, record: Mapping[str, Any]) -> JobRow:
    status = str(record.get("status", "error"))
    return JobRow(
        id=job.id,
        status=status if status in STATUS_EXIT else "error",
        exit_code=int(record.get("exit_code", 1)),
        error=f"failed in an earlier run, not retried (--retry-failed): {record.get('error', '')}",
        wall_time_s=record.get("wall_time"),
        worker=str(record.get("worker", "")),
    )


class _Lock:
    """``flock`` on ``OUTDIR/.lock``; the file is removed (while still locked) on release.

    Because a holder removes the file, a batch that opened it just before may lock a file
    no longer in the folder: it checks that the locked file is still ``OUTDIR/.lock`` and
    otherwise tries again. An empty ``.lock`` is the batch's own; a non-empty one (not
    written by a batch) is kept.
    """

    #: Attempts to lock before giving up (each lost only to a batch ending meanwhile).
    ATTEMPTS = 20

    def __init__(self, outdir: Path) -> None:
        self.path = outdir / LOCK_FILE
        self.fd = -1

    def __enter__(self) -> _Lock:
        for _ in range(self.ATTEMPTS):
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                os.close(fd)
                raise InvalidConfig(
                    "another batch is writing this folder", source=str(self.path.parent)
                ) from None
            try:
                same = os.path.samestat(os.fstat(fd), os.stat(self.path))
            except FileNotFoundError:
                same = False
            if same:
                self.fd = fd
                return self
            os.close(fd)  # removed by a batch that ended meanwhile: lock the new file
        raise InvalidConfig(
            "could not lock the folder (batches keep ending and starting on it)",
            source=str(self.path.parent),
        )

    def __exit__(self, *exc: object) -> None:
        try:
            if os.fstat(self.fd).st_size == 0:
                os.unlink(self.path)
        except OSError:
            pass
        finally:
            fcntl.flock(self.fd, fcntl.LOCK_UN)
            os.close(self.fd)


def _refuse_inputs_inside(job_list: Sequence[Job], outdir: Path) -> None:
    """Refuse (exit 2) a batch with an input inside a job's output folder (the batch
    replaces that folder, or removes it when the job fails)."""
    written: dict[Path, tuple[Path, str]] = {}  # what the batch writes -> (path, whose)
    for name, whose in [(j.id, f"the output folder of job {j.id!r}") for j in job_list] + [
        (SUMMARY_FILE, "the batch's summary"),
        (FAILED_DIR, "the batch's folder of failed jobs"),
    ]:
        target = outdir / name
        for form in (Path(os.path.abspath(target)), target.resolve()):
            written.setdefault(form, (target, whose))
    for job in job_list:
        for role, path in job.input_files():
            for form in (Path(os.path.abspath(path)), Path(path).resolve()):
                hit = next((written[p] for p in (form, *form.parents) if p in written), None)
                if hit is not None:
                    target, whose = hit
                    where = "is" if form == Path(os.path.abspath(target)) else "is inside"
                    raise InvalidConfig(
                        f"job {job.id!r}, input {role!r}: {path} {where} {target}, {whose}, "
                        "which the batch replaces; move the input or choose another -o"
                    )


def _refuse_foreign(job_ids: Sequence[str], outdir: Path) -> None:
    """Refuse (exit 2) a batch that would replace an ``OUTDIR/<id>`` or an
    ``OUTDIR/summary.csv`` it did not write."""
    summary = outdir / SUMMARY_FILE
    if summary.exists() or summary.is_symlink():
        try:
            with open(summary, newline="") as fh:
                ours = not summary.is_symlink() and fh.readline() == summary_csv([])
        except (OSError, UnicodeDecodeError):
            ours = False
        if not ours:
            raise InvalidConfig(
                f"{summary} is not a summary that cleanplan batch wrote, and the batch's "
                "summary would replace it; move it away or choose another -o"
            )
    for job_id in job_ids:
        folder = outdir / job_id
        if (folder.exists() or folder.is_symlink()) and not is_batch_folder(folder, job_id):
            raise InvalidConfig(foreign_folder_message(folder, job_id))


def run(
    jobs: str | Path | Sequence[Job] | Sequence[Mapping[str, Any]],
    outdir: str | Path,
    executor: str | BatchExecutor | None = None,
    workers: int | None = None,
    scheduler: Any = None,
    retry_failed: bool = False,
    progress: bool | TextIO = True,
    *,
    stages: Stages = DEFAULT_STAGES,
) -> BatchResult:
    """Run a batch of planning jobs into ``outdir``.

    Args:
        jobs: a jobs YAML file, a list of :class:`Job`, a list of job mappings, or a
            mapping laid out as a jobs file (``defaults`` / ``jobs`` / ``matrix``); the
            mappings' relative paths resolve against the working directory.
        outdir: output folder: ``<id>/`` per finished job, ``.failed/<id>.json`` per
            failed job, ``summary.csv``.
        executor: ``None`` (Dask when ``scheduler`` is given, else a local process pool),
            ``"local"``, ``"dask"``, ``"inline"`` or a :class:`BatchExecutor`.
        workers: local pool size (default: the number of cores).
        scheduler: Dask scheduler address ``tcp://HOST:PORT`` or a ``distributed.Client``.
        retry_failed: rerun jobs that failed in an earlier run with the same inputs.
        progress: report on stderr (``True``), not at all (``False``), or on a stream.
        stages: the stage functions (the tests replace the planning stage).

    Returns:
        The rows (also in ``OUTDIR/summary.csv``) and the exit code (0 or 5).

    Raises:
        JobsFileError: the jobs file is malformed (nothing has run).
        InvalidConfig: ``outdir`` is not a path or is a file; another batch holds it; ``OUTDIR/<id>`` exists and the batch
            did not write it; an input lies inside a job's output folder (nothing has run).
    """
    job_list = jobs_from(jobs)
    if not (progress is None or isinstance(progress, bool) or hasattr(progress, "write")):
        raise InvalidConfig(
            f"expected True, False or a text stream, got {progress!r}", field="progress"
        )
    engine = make_executor(executor, workers, scheduler)
    outdir = _output_folder(outdir)
    _refuse_inputs_inside(job_list, outdir)
    if job_list:
        engine.open()  # an unreachable scheduler fails here: no folder, summary or lock yet
    outdir.mkdir(parents=True, exist_ok=True)
    stream = sys.stderr if progress is True else (progress or None)
    with _Lock(outdir):
        rows: dict[str, JobRow] = {}
        tasks: dict[str, JobTask] = {}
        kept_failures = 0
        for job in job_list:
            inputs = read_inputs(job)
            digest = job_hash(job, inputs)
            manifest = read_complete(outdir, job.id)
            if manifest is not None and manifest.get("hash") == digest:
                rows[job.id] = _skipped_row(job, manifest)
                continue
            record = read_failed(outdir, job.id)
            if record is not None and record.get("hash") == digest and not retry_failed:
                rows[job.id] = _kept_failure_row(job, record)
                kept_failures += 1
                continue
            tasks[job.id] = JobTask(job, digest, inputs, stages)
        _refuse_foreign(list(tasks), outdir)  # before anything is written
        clean_stale(outdir)
        order = [j.id for j in job_list]

        def flush() -> None:
            write_summary(outdir, [rows[i] for i in order if i in rows])

        report = Progress(len(job_list), stream)
        failed_before = (
            f", {kept_failures} failed before (kept: --retry-failed runs them again)"
            if kept_failures
            else ""
        )
        report.header(
            f"cleanplan batch: {len(job_list)} jobs, {len(rows) - kept_failures} already done"
            f"{failed_before}, {len(tasks)} to run on {engine.describe()}"
        )
        for row in (rows[i] for i in order if i in rows):
            report.update(row.id, row.status, None, row.error, ran=False)
        flush()
        robots = tuple(
            sorted(
                {None if t.job.robot is None else str(t.job.robot) for t in tasks.values()}, key=str
            )
        )
        outcomes = engine.run(list(tasks.values()), robots) if tasks else iter(())
        try:
            for done in outcomes:
                outcome = commit(outdir, tasks[done.id], done)
                rows[outcome.id] = _row(outcome)
                flush()
                report.update(outcome.id, outcome.status, outcome.wall_time, outcome.error)
        finally:
            close = getattr(outcomes, "close", None)
            if close is not None:  # an interrupt: stop the workers now, not when collected
                close()
            report.finish()
    ordered = [rows[i] for i in order if i in rows]
    code = EXIT_SOME_FAILED if any(r.failed for r in ordered) else EXIT_ALL_OK
    return BatchResult(ordered, code)


def _output_folder(outdir: object) -> Path:
    """``outdir`` as a path, or :class:`InvalidConfig` when it is not a path or names
    something other than a folder."""
    if not isinstance(outdir, str | os.PathLike):
        raise InvalidConfig(
            f"the output folder must be a path, got {type(outdir).__name__}", field="outdir"
        )
    path = Path(outdir)
    if path.exists() and not path.is_dir():
        raise InvalidConfig("is not a folder", source=str(path))
    return path


def run_cli(
    jobs_file: str | Path,
    outdir: str | Path,
    workers: int | None = None,
    scheduler: str | None = None,
    retry_failed: bool = False,
) -> int:
    """``cleanplan batch JOBS.yaml -o OUTDIR [--workers N] [--scheduler ADDR] [--retry-failed]``.

    Progress goes to stderr, the summary table to stdout.

    Returns:
        0 when every job is ok, 5 when some failed.

    Raises:
        JobsFileError: a malformed jobs file (the CLI maps it to exit 2).
    """
    result = run(jobs_file, outdir, workers=workers, scheduler=scheduler, retry_failed=retry_failed)
    sys.stdout.write(summary_table(result.rows))
    sys.stdout.write(f"summary: {Path(outdir) / 'summary.csv'}\n")
    return result.exit_code
