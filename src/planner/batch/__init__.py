"""Batch plan generation (``cleanplan batch``): many jobs, resumable, in parallel.

A jobs file (:mod:`.jobs`) lists jobs, each a demonstration or a pattern and target
surfaces; :func:`run` plans every job into ``OUTDIR/<id>/`` on a local process pool or a
Dask cluster (:mod:`.executors`), skipping the jobs already done with the same inputs
(:mod:`.resume`), and writes ``OUTDIR/summary.csv`` (:mod:`.summary`).
"""

from .driver import EXIT_ALL_OK, EXIT_SOME_FAILED, BatchResult, run, run_cli
from .executors import BatchExecutor, DaskCluster, Inline, LocalPool, make_executor
from .jobs import Job, JobsFileError, load_jobs, parse_jobs
from .stages import DEFAULT_STAGES, PlanRequest, Stages
from .summary import JobRow

__all__ = [
    "DEFAULT_STAGES",
    "EXIT_ALL_OK",
    "EXIT_SOME_FAILED",
    "BatchExecutor",
    "BatchResult",
    "DaskCluster",
    "Inline",
    "Job",
    "JobRow",
    "JobsFileError",
    "LocalPool",
    "PlanRequest",
    "Stages",
    "load_jobs",
    "make_executor",
    "parse_jobs",
    "run",
    "run_cli",
]
