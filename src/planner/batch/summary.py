"""The batch summary: one row per job, ``OUTDIR/summary.csv`` and the final table.

``summary.csv`` columns: ``id, status, exit_code, error, duration_s, coverage, waypoints,
planning_time_s, wall_time_s, worker``. ``status`` is one of ``ok``, ``skipped`` (done by
an earlier run with the same inputs), ``rejected`` (exit 3), ``infeasible`` (4),
``invalid`` (2) or ``error`` (1). Rows follow the jobs file's order; the file is
rewritten atomically after every job, so a killed batch keeps the rows of every job
that finished.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Iterable
from dataclasses import asdict, dataclass, fields
from pathlib import Path

from extraction.io_atomic import write_text_atomic

__all__ = ["SUMMARY_FILE", "JobRow", "summary_table", "write_summary"]

#: Name of the summary inside OUTDIR.
SUMMARY_FILE = "summary.csv"
#: Significant digits of the numbers in the summary.
DIGITS = 6


@dataclass(frozen=True)
class JobRow:
    """One job's line of the summary.

    Attributes:
        id: job id.
        status: see the module docstring.
        exit_code: 0, 1, 2, 3 or 4.
        error: one-line message ("" when ok).
        duration_s: planned motion duration, summed over the job's surfaces [s].
        coverage: smallest covered fraction over the job's surfaces [-].
        waypoints: surface-path waypoints, summed over surfaces.
        planning_time_s: wall time of the planning stage [s].
        wall_time_s: wall time of the whole job on its worker [s].
        worker: ``hostname:pid`` or the Dask worker address.
    """

    id: str
    status: str
    exit_code: int
    error: str = ""
    duration_s: float | None = None
    coverage: float | None = None
    waypoints: int | None = None
    planning_time_s: float | None = None
    wall_time_s: float | None = None
    worker: str = ""

    @property
    def failed(self) -> bool:
        """Whether the job did not end ok."""
        return self.status not in ("ok", "skipped")


COLUMNS = tuple(f.name for f in fields(JobRow))


def _cell(value: object) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return "" if not math.isfinite(value) else f"{value:.{DIGITS}g}"
    return str(value)


def summary_csv(rows: Iterable[JobRow]) -> str:
    """The CSV text of ``rows``."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(COLUMNS)
    for row in rows:
        writer.writerow([_cell(v) for v in asdict(row).values()])
    return buf.getvalue()


def write_summary(outdir: Path, rows: Iterable[JobRow]) -> None:
    """Write ``OUTDIR/summary.csv`` atomically."""
    write_text_atomic(Path(outdir) / SUMMARY_FILE, summary_csv(rows))


def summary_table(rows: list[JobRow]) -> str:
    """A plain aligned table for stdout, and a count line."""
    head = ("id", "status", "duration [s]", "coverage", "waypoints", "error")
    body = [
        (
            r.id,
            r.status,
            "" if r.duration_s is None else f"{r.duration_s:.2f}",
            "" if r.coverage is None else f"{r.coverage:.3f}",
            "" if r.waypoints is None else str(r.waypoints),
            r.error,
        )
        for r in rows
    ]
    table = [head, *body]
    widths = [max(len(line[c]) for line in table) for c in range(5)]
    lines = [
        "  ".join(f"{c:<{w}}" for c, w in zip(line[:5], widths, strict=True)) + "  " + line[5]
        for line in table
    ]
    ok = sum(r.status == "ok" for r in rows)
    skipped = sum(r.status == "skipped" for r in rows)
    failed = sum(r.failed for r in rows)
    lines.append(f"{len(rows)} jobs: {ok} ok, {skipped} skipped (unchanged), {failed} failed")
    return "\n".join(line.rstrip() for line in lines) + "\n"
