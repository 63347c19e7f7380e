"""Running one job on a worker (:func:`execute`).

A worker needs nothing but cleanplan: :func:`execute` receives the job's input files as
bytes (:class:`JobTask`), writes them into a private temporary folder, runs the stages
there and returns every output file as bytes (:class:`JobOutcome`). It never raises: a
failure becomes an outcome with its status and exit code. The submitting side writes
the outputs into the job's folder (:mod:`planner.batch.folder`).

Per job the outputs are ``pattern.json``, and per surface (by file stem) ``<stem>.path.csv``,
``<stem>.plan.json``, ``<stem>.check.json`` and, with ``figures``, ``<stem>.path.png`` and
``<stem>.plan.png``.
"""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import socket
import sys
import tempfile
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from extraction.errors import DemonstrationRejected, InvalidInput

from ..errors import Infeasible, InvalidConfig
from .jobs import Job
from .resume import InputFile
from .stages import DEFAULT_STAGES, PlanRequest, Stages, default_tool

__all__ = [
    "STATUS_EXIT",
    "CheckFailed",
    "JobOutcome",
    "JobTask",
    "crashed_outcome",
    "execute",
    "jsonable",
]

#: Exit code of each job status (the exit codes of docs/formats.md; ``skipped`` reuses a finished job).
STATUS_EXIT = {"ok": 0, "skipped": 0, "rejected": 3, "infeasible": 4, "invalid": 2, "error": 1}


class CheckFailed(Infeasible):
    """A plan was made but ``planner.check`` does not pass it (exit 4).

    Attributes:
        surface: the surface's name (file stem).
        failed: names of the failing checks.
        report: the full check report (``CheckReport.to_dict()``).
    """

    def __init__(self, surface: str, failed: list[str], report: dict[str, Any]) -> None:
        self.surface = surface
        self.failed = list(failed)
        self.report = report
        super().__init__(f"plan for {surface!r} fails check: {', '.join(failed) or 'unknown'}")


@dataclass(frozen=True)
class JobTask:
    """Everything a worker needs to run one job.

    Attributes:
        job: the job, with the submitting machine's paths.
        hash: the job's content hash (:func:`planner.batch.resume.job_hash`).
        inputs: the input files' bytes by role.
        stages: the stage functions to run.
    """

    job: Job
    hash: str
    inputs: dict[str, InputFile]
    stages: Stages = DEFAULT_STAGES


@dataclass(frozen=True)
class JobOutcome:
    """What running one job gave.

    Attributes:
        id: the job id.
        status: ``ok``, ``rejected``, ``infeasible``, ``invalid`` or ``error``.
        exit_code: the status's exit code (:data:`STATUS_EXIT`).
        error: one-line message, ``""`` when ok.
        files: output name -> bytes (only when ok).
        summary: ``duration`` [s] (sum over surfaces), ``coverage`` [-] (the smallest),
            ``waypoints`` (sum), ``planning_time`` [s] (sum); entries absent when unknown.
        surfaces: per surface, ``{"name", "plan", "check_passed"}``.
        timings: wall time of each stage summed over surfaces [s].
        wall_time: the job's wall time on the worker [s].
        worker: ``hostname:pid`` or the Dask worker address.
        detail: extra data of a failure (traceback, failing checks), JSON-ready.
    """

    id: str
    status: str
    exit_code: int
    error: str = ""
    files: dict[str, bytes] = field(default_factory=dict)
    summary: dict[str, float] = field(default_factory=dict)
    surfaces: list[dict[str, Any]] = field(default_factory=list)
    timings: dict[str, float] = field(default_factory=dict)
    wall_time: float = 0.0
    worker: str = ""
    detail: dict[str, Any] = field(default_factory=dict)


# ---------------------------------------------------------------------------- worker
def worker_name() -> str:
    """This worker: the Dask worker's address inside a Dask worker, else ``hostname:pid``."""
    if "distributed" in sys.modules:
        try:
            from distributed import get_worker

            return str(get_worker().address)
        except (ImportError, ValueError):
            pass
    return f"{socket.gethostname()}:{os.getpid()}"


def _materialize(task: JobTask, root: Path) -> tuple[Job, dict[str, str]]:
    """Write the inputs under ``root``; the job with local paths, and local -> original."""
    local: dict[str, Path] = {}
    back: dict[str, str] = {}
    for k, (role, inp) in enumerate(sorted(task.inputs.items())):
        folder = root / f"in{k}"
        folder.mkdir(parents=True)
        target = folder / inp.path.name
        if isinstance(inp.content, dict):
            for rel, data in inp.content.items():
                (target / rel).parent.mkdir(parents=True, exist_ok=True)
                (target / rel).write_bytes(data)
        else:
            target.write_bytes(inp.content)
        local[role] = target
        back[str(target)] = str(inp.path)
    job = task.job
    changes: dict[str, Any] = {
        key: local[key] for key in ("demo", "pattern", "training_surface", "robot") if key in local
    }
    changes["surfaces"] = tuple(local[f"surfaces[{k}]"] for k in range(len(job.surfaces)))
    return dataclasses.replace(job, **changes), back


def _run_stages(
    job: Job, out: Path, stages: Stages, back: dict[str, str] | None = None
) -> tuple[dict, list, dict]:
    """Run the job's stages into ``out``; ``back`` maps the worker's private input paths to
    the submitter's, put back into what the outputs quote (the check report names the
    robot file it read), so that the same inputs give the same bytes."""
    from extraction import load_pattern, load_surface, save_pattern

    from ..path import save_path

    timings = {"extract": 0.0, "synthesize": 0.0, "plan": 0.0, "check": 0.0}
    t = time.perf_counter()
    if job.pattern is not None:
        pattern = load_pattern(job.pattern)
        shutil.copyfile(job.pattern, out / "pattern.json")
    else:
        pattern = stages.extract(job)
        save_pattern(pattern, out / "pattern.json")
    timings["extract"] = time.perf_counter() - t
    tool = job.tool or default_tool(pattern)
    per_surface = []
    for k, (file, stem) in enumerate(zip(job.surfaces, job.stems, strict=True)):
        surface = load_surface(file)
        t = time.perf_counter()
        path = stages.synthesize(pattern, surface, tool, job.settings)
        save_path(path, out / f"{stem}.path.csv")
        if job.figures:
            from ..figures import figure_paths

            figure_paths(pattern, [(surface, path)], out / f"{stem}.path.png")
        timings["synthesize"] += time.perf_counter() - t
        request = PlanRequest(
            robot=None if job.robot is None else str(job.robot),
            tool=tool,
            torso=job.torso,
            rate=job.rate,
            base_pose=job.bases[k] if job.bases else None,
            settings=job.settings,
        )
        plan_file = out / f"{stem}.plan.json"
        t = time.perf_counter()
        summary = stages.plan(
            pattern, surface, request, plan_file, out / f"{stem}.plan.png" if job.figures else None
        )
        timings["plan"] += time.perf_counter() - t
        t = time.perf_counter()
        passed, report = stages.check(plan_file, robot=request.robot)
        text = _restore_paths(json.dumps(report, indent=2, sort_keys=True), back or {})
        report = json.loads(text)
        (out / f"{stem}.check.json").write_text(text + "\n")
        timings["check"] += time.perf_counter() - t
        per_surface.append({"name": stem, "plan": jsonable(summary), "check_passed": passed})
        if not passed:
            items = report.get("items", [])
            failed = [i.get("name", "?") for i in items if not i.get("passed", True)]
            raise CheckFailed(stem, failed, report)
    plans = [s["plan"] for s in per_surface]
    total = {
        "duration": sum(float(p.get("duration", 0.0)) for p in plans),
        "coverage": min(float(p.get("coverage", 0.0)) for p in plans),
        "waypoints": sum(int(p.get("waypoints", 0)) for p in plans),
        "planning_time": timings["plan"],
    }
    return total, per_surface, timings


def _status(exc: BaseException) -> str:
    if isinstance(exc, DemonstrationRejected):
        return "rejected"
    if isinstance(exc, Infeasible):
        return "infeasible"
    if isinstance(exc, InvalidInput | InvalidConfig):
        return "invalid"
    return "error"


def _restore_paths(text: str, back: dict[str, str]) -> str:
    """``text`` with the worker's private paths replaced by the submitter's (longest first)."""
    for local, original in sorted(back.items(), key=lambda kv: -len(kv[0])):
        text = text.replace(local, original)
    return text


def execute(task: JobTask) -> JobOutcome:
    """Run one job in a private temporary folder; never raises (see :class:`JobOutcome`)."""
    start = time.perf_counter()
    worker = worker_name()
    root: Path | None = None
    back: dict[str, str] = {}
    try:
        # made inside the try: a worker stopped right after would otherwise keep it
        root = Path(tempfile.mkdtemp(prefix=f"cleanplan-{task.job.id}-"))
        job, back = _materialize(task, root / "inputs")
        out = root / "out"
        out.mkdir()
        back[str(out)] = f"<outdir>/{task.job.id}"
        summary, surfaces, timings = _run_stages(job, out, task.stages, back)
        files = {p.name: p.read_bytes() for p in sorted(out.iterdir()) if p.is_file()}
        return JobOutcome(
            id=task.job.id,
            status="ok",
            exit_code=0,
            files=files,
            summary=summary,
            surfaces=surfaces,
            timings=timings,
            wall_time=time.perf_counter() - start,
            worker=worker,
        )
    except Exception as exc:  # noqa: BLE001 - isolation: every failure becomes an outcome
        status = _status(exc)
        message = " ".join(_restore_paths(str(exc), back).split()) or type(exc).__name__
        if status == "error":
            message = f"internal error: {type(exc).__name__}: {message}"
        detail: dict[str, Any] = {"exception": type(exc).__name__}
        if status == "error":
            detail["traceback"] = _restore_paths(traceback.format_exc(), back)
        if isinstance(exc, CheckFailed):
            detail["check"] = exc.report
        return JobOutcome(
            id=task.job.id,
            status=status,
            exit_code=STATUS_EXIT[status],
            error=message,
            wall_time=time.perf_counter() - start,
            worker=worker,
            detail=jsonable(detail),
        )
    finally:
        if root is not None:
            shutil.rmtree(root, ignore_errors=True)


def crashed_outcome(task: JobTask, message: str) -> JobOutcome:
    """The outcome of a job whose worker died or could not be reached."""
    return JobOutcome(id=task.job.id, status="error", exit_code=1, error=" ".join(message.split()))


def jsonable(value: Any) -> Any:
    """``value`` with numpy scalars and arrays, tuples and paths made JSON types."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [jsonable(v) for v in value]
    if isinstance(value, bool | int | float | str) or value is None:
        return value
    if hasattr(value, "tolist"):
        return jsonable(value.tolist())
    return str(value)
