"""The jobs file of ``cleanplan batch``: parsing, defaults, matrix expansion, validation.

A jobs file (YAML, see ``docs/formats.md``) has three top-level keys:

* ``defaults``: a mapping inherited by every job (a job's own keys win; a default
  ``topic`` reaches only the jobs whose demo is a bag, not those with a CSV demo);
* ``jobs``: a list of job mappings;
* ``matrix``: a mapping (or a list of them) whose ``base`` is a partial job and whose
  other keys each give a list of values; their product makes one job per combination,
  in file order (the first key varies slowest). A matrix job's id is made from its
  values (paths by their stem, lists joined by ``+``), prefixed by ``base.id`` if given;
  ids that would collide name parent folders too (see :mod:`planner.batch.matrix`).

Every relative path resolves against the jobs file's folder. The whole file is
validated before any work starts: the first problem raises :class:`JobsFileError`
naming the file, the job (id, or index when it has none) and the field.
"""

from __future__ import annotations

import dataclasses
import os
import re
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from extraction.io_read import unreadable
from extraction.io_yaml import load_yaml

from ..errors import InvalidConfig
from ..validation import require_rate
from .fields import (
    bases,
    check_pattern,
    check_placement,
    check_robot,
    check_surface,
    check_tool,
    existing_file,
    number,
    optional,
    plan_settings,
)

__all__ = [
    "DEFAULT_RATE",
    "JOB_KEYS",
    "Job",
    "JobsFileError",
    "load_jobs",
    "parse_jobs",
]

#: Keys a job may have.
JOB_KEYS = (
    "id",
    "demo",
    "pattern",
    "training_surface",
    "topic",
    "surfaces",
    "tool",
    "robot",
    "torso",
    "bases",
    "rate",
    "figures",
    "set",
)
#: Keys holding one file path.
PATH_KEYS = ("demo", "pattern", "training_surface", "robot")
#: Top-level keys of a jobs file.
FILE_KEYS = ("defaults", "jobs", "matrix")
#: Sample rate of a plan when neither the job nor the defaults give one [Hz]; the
#: the plan file's default period of 0.01 s (docs/formats.md).
DEFAULT_RATE = 100.0
#: A job id names a folder: letters, digits, '.', '_', '-', '+', '=', not starting with '.'.
ID_PATTERN = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9._+=-]*$")
#: Names in OUTDIR that are not job folders (the summary; other entries start with '.').
RESERVED_IDS = ("summary.csv",)
#: Longest job id [characters]; keeps OUTDIR/<id>/<stem>.plan.json under common path limits.
MAX_ID_LENGTH = 120


class JobsFileError(InvalidConfig):
    """A jobs file is malformed (exit 2).

    Attributes:
        source: the jobs file (or ``"<jobs>"`` for a parsed list).
        job: the job's id, or ``"#<index>"`` (0-based) when it has none; ``None`` for a
            file-level problem.
        field: the job key that is wrong, or ``None``.
    """

    def __init__(
        self, message: str, *, source: str, job: str | None = None, field: str | None = None
    ) -> None:
        parts = []
        if job is not None:
            parts.append(f"job {job}")
        if field is not None:
            parts.append(f"field '{field}'")
        text = f"{', '.join(parts)}: {message}" if parts else message
        super().__init__(text, source=source)
        self.job = job
        self.field = field


@dataclass(frozen=True)
class Job:
    """One resolved job: every path absolute, every default applied.

    Attributes:
        id: unique name; the output folder is ``OUTDIR/<id>/``.
        surfaces: target surface YAML files, at least one; their stems name the outputs.
        demo: demonstration (CSV / ROS bag) to extract the pattern from, or ``None``.
        pattern: pattern JSON to use instead of a demonstration, or ``None``.
        training_surface: surface YAML of the demonstration, or ``None`` (estimated).
        topic: PoseStamped topic of a bag demonstration, or ``None``.
        tool: tool name from ``robots/tools.yaml``, or ``None`` (chosen by the pattern's
            class, as ``cleanplan plan`` does).
        robot: robot YAML, or ``None`` for the bundled PR2.
        torso: held torso height [m], or ``None`` (the robot file's).
        bases: one base pose ``(x, y, yaw)`` [m, m, rad] or ``None`` (the robot file's)
            per surface, same length as ``surfaces``.
        rate: sample rate of the plans [Hz], > 0.
        figures: also draw PNG figures of the path and the plan.
        settings: the plans' ``GROUP.NAME=VALUE`` overrides (the jobs file's ``set``, as
            ``cleanplan plan --set``), in the file's order.
    """

    id: str
    surfaces: tuple[Path, ...]
    demo: Path | None = None
    pattern: Path | None = None
    training_surface: Path | None = None
    topic: str | None = None
    tool: str | None = None
    robot: Path | None = None
    torso: float | None = None
    bases: tuple[tuple[float, float, float] | None, ...] = field(default=())
    rate: float = DEFAULT_RATE
    figures: bool = False
    settings: tuple[str, ...] = ()

    @property
    def stems(self) -> tuple[str, ...]:
        """The output name of each surface (its file stem)."""
        return tuple(p.stem for p in self.surfaces)

    def input_files(self) -> list[tuple[str, Path]]:
        """Every input file as ``(role, path)``; surfaces as ``surfaces[k]``."""
        out = [(key, getattr(self, key)) for key in PATH_KEYS if getattr(self, key) is not None]
        out += [(f"surfaces[{k}]", p) for k, p in enumerate(self.surfaces)]
        return out

    def options(self) -> dict[str, Any]:
        """The job's non-file options, JSON-ready (for hashes and manifests); ``set`` only
        when given, so that the jobs without it keep the hashes they had before it."""
        options = {
            "topic": self.topic,
            "tool": self.tool,
            "torso": self.torso,
            "bases": [None if b is None else list(b) for b in self.bases],
            "rate": self.rate,
            "figures": self.figures,
            "stems": list(self.stems),
        }
        if self.settings:
            options["set"] = list(self.settings)
        return options


# ----------------------------------------------------------------------------- parsing
def load_jobs(path: str | Path) -> list[Job]:
    """Read and validate a jobs YAML file.

    Raises:
        JobsFileError: missing file, bad YAML, or any bad job (names job and field).
    """
    path = Path(path)
    source = path.name
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise JobsFileError("file not found", source=str(path)) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise JobsFileError(unreadable(exc), source=str(path)) from None
    try:
        data = load_yaml(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = "" if mark is None else f" at line {mark.line + 1}"
        raise JobsFileError(f"malformed YAML{where}", source=source) from None
    except RecursionError:
        raise JobsFileError("not a jobs file: YAML nested too deeply", source=source) from None
    except ValueError as exc:  # an integer of over 4300 digits (Python's conversion limit)
        raise JobsFileError(f"unreadable number: {str(exc).split(';')[0]}", source=source) from None
    return parse_jobs(data, path.resolve().parent, source=source)


def parse_jobs(data: Any, base_dir: str | Path, *, source: str = "<jobs>") -> list[Job]:
    """Validate a parsed jobs file (or a bare list of job mappings).

    Args:
        data: the YAML content: a mapping with ``defaults`` / ``jobs`` / ``matrix``, or a
            list of job mappings.
        base_dir: folder against which relative paths resolve.
        source: the file name used in messages.

    Returns:
        The jobs in file order: ``jobs`` first, then each matrix's product.

    Raises:
        JobsFileError: the first problem found.
    """
    base_dir = Path(base_dir)
    if isinstance(data, list):
        data = {"jobs": data}
    if not isinstance(data, dict):
        raise JobsFileError("expected a mapping with 'jobs' and/or 'matrix'", source=source)
    unknown = [k for k in data if k not in FILE_KEYS]
    if unknown:
        raise JobsFileError(
            f"unknown top-level key {unknown[0]!r}; known: {', '.join(FILE_KEYS)}", source=source
        )
    defaults = data.get("defaults") or {}
    if not isinstance(defaults, dict):
        raise JobsFileError("'defaults' must be a mapping", source=source)
    check_job_keys(defaults, source, "defaults", allow_id=False)
    # a default topic reaches only the jobs whose demo is a bag (_default_topic)
    inherited = {k: v for k, v in defaults.items() if k != "topic"}
    raw_jobs = data.get("jobs") or []
    if not isinstance(raw_jobs, list):
        raise JobsFileError("'jobs' must be a list of mappings", source=source)
    entries: list[tuple[str, dict]] = []
    for k, entry in enumerate(raw_jobs):
        label = _label(entry, k)
        if not isinstance(entry, dict):
            raise JobsFileError("expected a mapping", source=source, job=label)
        check_job_keys(entry, source, label)
        if "id" not in entry:
            raise JobsFileError("missing key", source=source, job=label, field="id")
        entries.append((label, {**inherited, **entry}))
    from .matrix import expand_matrix

    matrices = data.get("matrix")
    if matrices is not None:
        for m, matrix in enumerate(matrices if isinstance(matrices, list) else [matrices]):
            entries += expand_matrix(
                matrix,
                inherited,
                source,
                f"matrix[{m}]" if isinstance(matrices, list) else "matrix",
            )
    if "topic" in defaults:
        entries = [(label, _default_topic(entry, defaults["topic"])) for label, entry in entries]
    if not entries:
        raise JobsFileError("no jobs: give 'jobs' or 'matrix'", source=source)
    jobs: list[Job] = []
    seen: dict[str, str] = {}
    robots_checked: set[Path] = set()
    tools: list[str] = []
    models: dict = {}
    for label, entry in entries:
        job = _build(entry, base_dir, source, label, robots_checked, tools, models)
        if job.id in seen:
            raise JobsFileError(
                f"duplicate id (also {seen[job.id]})", source=source, job=label, field="id"
            )
        seen[job.id] = label
        jobs.append(job)
    return jobs


def _default_topic(entry: dict, topic: Any) -> dict:
    """``entry`` with the defaults' ``topic`` when it gives none of its own and its demo
    is not a CSV (a topic names a bag's pose topic; a mix of CSV and bag demos shares one
    default)."""
    demo = entry.get("demo")
    if "topic" in entry or (isinstance(demo, str) and demo.lower().endswith(".csv")):
        return entry
    return {**entry, "topic": topic}


def _label(entry: Any, index: int) -> str:
    if isinstance(entry, dict) and isinstance(entry.get("id"), str):
        return repr(entry["id"])
    return f"#{index}"


def check_job_keys(entry: dict, source: str, label: str, *, allow_id: bool = True) -> None:
    for key in entry:
        if key not in JOB_KEYS or (key == "id" and not allow_id):
            raise JobsFileError(
                f"unknown key; known: {', '.join(k for k in JOB_KEYS if allow_id or k != 'id')}",
                source=source,
                job=None if label == "defaults" else label,
                field=f"defaults.{key}" if label == "defaults" else str(key),
            )


# ---------------------------------------------------------------------------- one job
def _bundled_name(value: Any, base_dir: Path) -> bool:
    """True when ``value`` names a bundled robot (``pr2``, ``panda``, ``ur5``) and no file of
    that name lies beside the jobs file (a file wins, as in ``--robot``)."""
    from ..robot import bundled_robots

    if not (isinstance(value, str) and value in bundled_robots()):
        return False
    return not (base_dir / value).is_file()


def _unknown_name(value: Any, base_dir: Path) -> bool:
    """True when ``value`` is neither a bundled robot nor a file beside the jobs file, and
    not a YAML file name either: it is told the bundled names, as ``--robot`` is."""
    from ..robot.description import looks_like_a_robot_name

    if not (isinstance(value, str) and value and looks_like_a_robot_name(value)):
        return False
    try:
        return not (base_dir / Path(value).expanduser()).exists()
    except OSError:  # e.g. a name too long: existing_file says so
        return False


def _bundled_file(name: str) -> Path:
    """The installed YAML file of the bundled robot ``name``."""
    import importlib.resources

    return Path(str(importlib.resources.files("planner.robots") / f"{name}.yaml"))


def _failure(source: str, label: str) -> Callable[[str, str], JobsFileError]:
    """``fail(message, key)``: the :class:`JobsFileError` of job ``label`` in ``source``,
    field ``key`` (what the field checks raise)."""

    def fail(message: str, key: str) -> JobsFileError:
        return JobsFileError(message, source=source, job=label, field=key)

    return fail


def _build(
    entry: dict,
    base_dir: Path,
    source: str,
    label: str,
    robots_checked: set[Path],
    tools: list[str],
    models: dict,
) -> Job:
    fail = _failure(source, label)
    job_id = entry.get("id")
    if not isinstance(job_id, str) or not ID_PATTERN.match(job_id):
        raise fail(
            f"must be a folder name (letters, digits, '.', '_', '-', '+', '='), got {job_id!r}",
            "id",
        )
    if job_id in RESERVED_IDS:
        raise fail(f"{job_id!r} is reserved for the batch's own files", "id")
    if len(job_id) > MAX_ID_LENGTH:
        raise fail(f"longer than {MAX_ID_LENGTH} characters", "id")
    has_demo, has_pattern = entry.get("demo") is not None, entry.get("pattern") is not None
    if has_demo == has_pattern:
        raise fail(
            "give exactly one of 'demo' and 'pattern'"
            if has_demo
            else "missing: give 'demo' or 'pattern'",
            "demo",
        )
    if has_pattern and entry.get("training_surface") is not None:
        raise fail("only with 'demo' (a pattern carries its training surface)", "training_surface")
    paths = {}
    for key in PATH_KEYS:
        value = entry.get(key)
        if key == "robot" and _bundled_name(value, base_dir):
            paths[key] = _bundled_file(str(value))
            continue
        if key == "robot" and _unknown_name(value, base_dir):
            from ..robot.description import unknown_robot

            raise fail(unknown_robot(value), key)
        paths[key] = (
            None
            if value is None
            else existing_file(value, base_dir, fail, key, allow_dir=key == "demo")
        )
    surfaces = entry.get("surfaces")
    if isinstance(surfaces, str):
        raise fail("expected a list of surface files, got a string", "surfaces")
    if not isinstance(surfaces, list) or not surfaces:
        raise fail("expected a non-empty list of surface files", "surfaces")
    surface_paths = tuple(existing_file(s, base_dir, fail, "surfaces") for s in surfaces)
    stems = [p.stem for p in surface_paths]
    for s in stems:
        if stems.count(s) > 1:
            raise fail(
                f"two surfaces share the name {s!r}: their outputs would collide", "surfaces"
            )
    for key, p in [("training_surface", paths["training_surface"])] + [
        ("surfaces", p) for p in surface_paths
    ]:
        if p is not None:
            check_surface(p, fail, key)
    if paths["pattern"] is not None:
        check_pattern(paths["pattern"], fail)
    tool = optional(entry, "tool", str, fail)
    if tool is not None:
        check_tool(tool, fail, tools)
    if paths["robot"] is not None and paths["robot"] not in robots_checked:
        check_robot(paths["robot"], fail)
        robots_checked.add(paths["robot"])
    torso = number(entry, "torso", fail, positive=False)
    rate = number(entry, "rate", fail, positive=True)
    if rate is not None:
        try:
            require_rate(rate)
        except InvalidConfig as exc:
            raise fail(str(exc).split(": ", 1)[-1], "rate") from None
    figures = optional(entry, "figures", bool, fail)
    settings = plan_settings(entry.get("set"), fail)
    loading = next((v for v in settings if v.startswith("load.")), None)
    if loading is not None and paths["demo"] is None:
        raise fail(f"{loading!r} reads a demonstration; the job has a pattern", "set")
    topic = optional(entry, "topic", str, fail)
    if topic is not None and paths["demo"] is not None and paths["demo"].suffix.lower() == ".csv":
        raise fail(f"applies to bags only; the demo {entry['demo']} is a CSV", "topic")
    poses = bases(entry.get("bases"), len(surface_paths), fail)
    check_placement(paths["robot"], torso, poses, surface_paths, fail, models)
    return Job(
        id=job_id,
        surfaces=surface_paths,
        demo=paths["demo"],
        pattern=paths["pattern"],
        training_surface=paths["training_surface"],
        topic=topic,
        tool=tool,
        robot=paths["robot"],
        torso=torso,
        bases=poses,
        rate=DEFAULT_RATE if rate is None else rate,
        figures=bool(figures),
        settings=settings,
    )


def _checked_job(job: Job) -> Job:
    """A Python-built job checked as its jobs-file entry would be (every file exists and
    reads, one of demo and pattern, surfaces, bases, settings, id): JobsFileError naming
    the job and field, as for a mapping; the job itself is kept, its paths as Paths."""

    def text(value: Any) -> Any:
        return str(value) if isinstance(value, os.PathLike) else value

    surfaces = job.surfaces
    entry = {
        "id": job.id,
        "surfaces": surfaces if isinstance(surfaces, str) else [text(p) for p in surfaces],
        "demo": text(job.demo),
        "pattern": text(job.pattern),
        "training_surface": text(job.training_surface),
        "topic": job.topic,
        "tool": job.tool,
        "robot": text(job.robot),
        "torso": job.torso,
        "bases": None if not job.bases else [None if b is None else list(b) for b in job.bases],
        "rate": job.rate,
        "figures": job.figures,
        "set": list(job.settings) if job.settings else None,
    }
    entry = {k: v for k, v in entry.items() if v is not None}
    parse_jobs([entry], Path.cwd())
    as_path = {
        k: Path(getattr(job, k))
        for k in PATH_KEYS
        if getattr(job, k) is not None
        and not (k == "robot" and _bundled_name(job.robot, Path.cwd()))
    }
    return dataclasses.replace(job, surfaces=tuple(Path(p) for p in job.surfaces), **as_path)


def jobs_from(
    jobs: str | Path | Sequence[Job] | Sequence[Mapping], base_dir: Path | None = None
) -> list[Job]:
    """Jobs from a jobs file, a list of :class:`Job`, a list of job mappings, or a
    mapping laid out as a jobs file (``defaults`` / ``jobs`` / ``matrix``)."""
    if isinstance(jobs, str | os.PathLike):
        return load_jobs(jobs)
    if isinstance(jobs, Mapping):
        return parse_jobs(dict(jobs), base_dir or Path.cwd())
    if isinstance(jobs, bytes) or not isinstance(jobs, Iterable):
        raise JobsFileError(
            "expected a jobs file path, a mapping laid out as a jobs file, or a list of jobs;"
            f" got {type(jobs).__name__}",
            source="<jobs>",
        )
    items = list(jobs)
    odd = next((k for k, j in enumerate(items) if not isinstance(j, Job | Mapping)), None)
    if odd is not None:
        raise JobsFileError(
            f"job {odd} is of type {type(items[odd]).__name__}: give a Job or a mapping",
            source="<jobs>",
        )
    if all(isinstance(j, Job) for j in items):
        ids = [j.id for j in items]
        dup = next((i for i in ids if ids.count(i) > 1), None)
        if dup is not None:
            raise JobsFileError("duplicate id", source="<jobs>", job=repr(dup), field="id")
        # built in Python: checked as the same job in a jobs file would be, and kept as
        # given (so their hashes are what they were), their paths as Paths
        return [_checked_job(job) for job in items]  # type: ignore[arg-type]
    if any(isinstance(j, Job) for j in items):
        raise JobsFileError("give a list of Job objects or of mappings, not both", source="<jobs>")
    return parse_jobs([dict(j) for j in items], base_dir or Path.cwd())
