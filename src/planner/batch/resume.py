"""Resuming a batch: content hashes of jobs, and the on-disk state of an output folder.

A job is *complete* when ``OUTDIR/<id>/job.json`` exists (it is written last, and the
folder is renamed into place only after it), its ``hash`` equals the job's current
content hash and every output it lists is in the folder with the bytes it hashed
(:func:`read_complete`). A job that *failed* has no folder, only
``OUTDIR/.failed/<id>.json``.

A folder ``OUTDIR/<id>`` is the batch's own (:func:`is_batch_folder`), and may be
replaced, only when it is empty or holds nothing but a ``job.json`` of this job and
outputs that manifest lists; anything else (a user's folder, the job's own inputs) is
never touched.

The content hash is the sha256 of: the cleanplan version, the bundled tool (and, when
the job names no robot, robot) descriptions, the job's resolved options, for every
input file its role, its name and the sha256 of its bytes, and the sha256 of the URDF
and SRDF the robot YAML names (:func:`robot_files`; for a bundled robot,
example-robot-data's files). Paths themselves are not hashed, so moving a whole project
folder keeps its results valid.

The URDF and SRDF travel by path, not by content: the robot YAML shipped to a worker
names them by absolute path (:func:`_robot_content`), resolved as the robot loader
resolves them, so that a URDF's ``package://`` meshes are still found beside the
original. A worker must therefore see them at that path (the local pool, or a Dask
cluster on the submitting machine or with the same files at the same paths).
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import importlib.resources
import json
import os
import re
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from extraction.io_atomic import write_text_atomic
from extraction.io_yaml import load_yaml

from ..errors import InvalidConfig
from ..robot import DEFAULT_ROBOT, bundled_robots
from .jobs import Job

__all__ = [
    "FAILED_DIR",
    "MANIFEST",
    "InputFile",
    "cleanplan_version",
    "clean_stale",
    "clear_failed",
    "foreign_entries",
    "is_batch_folder",
    "job_hash",
    "read_failed",
    "read_inputs",
    "read_complete",
    "read_manifest",
    "robot_files",
    "write_failed",
]

#: Keys of a robot YAML that name a file of the robot model.
ROBOT_FILE_KEYS = ("urdf", "srdf")
#: Name of the manifest inside a job folder; its presence marks the folder complete.
MANIFEST = "job.json"
#: Folder (inside OUTDIR) of the records of failed jobs, one ``<id>.json`` each.
FAILED_DIR = ".failed"
#: Prefix of a job folder under construction: ``OUTDIR/.tmp-<id>-<random>/``.
TMP_PREFIX = ".tmp-"
#: Prefix of a replaced job folder waiting to be deleted.
OLD_PREFIX = ".old-"
#: Format tag of the manifest and of the failed-job records.
MANIFEST_FORMAT = "cleanplan.batch_job/1"
#: Distribution whose version is part of every hash.
DISTRIBUTION = "cleanplan"
#: Name of a folder a batch builds or retires: ``.tmp-<id>-<8 hex>`` or ``.old-<id>-<8 hex>``.
STALE_NAME = re.compile(r"^\.(tmp|old)-[A-Za-z0-9_][A-Za-z0-9._+=-]*-[0-9a-f]{8}$")


@dataclass(frozen=True)
class InputFile:
    """The bytes of one input, as shipped to a worker.

    Attributes:
        role: ``demo``, ``pattern``, ``training_surface``, ``robot`` or ``surfaces[k]``.
        path: the file (or ROS 2 bag folder) on the submitting machine.
        content: the file's bytes, or for a folder a mapping relative path -> bytes (for
            the robot YAML, the bytes with its URDF and SRDF named by absolute path).
        sha256: hex digest of the file's own bytes (the folder's files).
    """

    role: str
    path: Path
    content: bytes | dict[str, bytes]
    sha256: str


def cleanplan_version() -> str:
    """The installed cleanplan version (``"unknown"`` when not installed)."""
    try:
        return importlib.metadata.version(DISTRIBUTION)
    except importlib.metadata.PackageNotFoundError:
        return "unknown"


def _read(path: Path) -> tuple[bytes | dict[str, bytes], str]:
    digest = hashlib.sha256()
    if path.is_dir():
        content: dict[str, bytes] = {}
        for f in sorted(p for p in path.rglob("*") if p.is_file()):
            rel = f.relative_to(path).as_posix()
            data = f.read_bytes()
            content[rel] = data
            digest.update(rel.encode() + b"\0" + hashlib.sha256(data).digest())
        return content, digest.hexdigest()
    data = path.read_bytes()
    return data, hashlib.sha256(data).hexdigest()


def _robot_yaml(robot: Path | None) -> tuple[dict, Path | None] | None:
    """(mapping, folder for relative paths) of a job's robot YAML (``None``: the default
    robot), or ``None`` when it cannot be read (the job then fails with the loader's
    message)."""
    from ..robot.description import robot_source

    try:
        _, text, folder = robot_source(robot)
        data = load_yaml(text)
    except (InvalidConfig, yaml.YAMLError, RecursionError, ValueError):
        return None
    return (data, folder) if isinstance(data, dict) else None


def robot_files(robot: Path | None) -> dict[str, Path]:
    """The URDF and SRDF a job's robot YAML names, by key (``urdf``, ``srdf``), resolved
    as :func:`planner.robot.load_robot` resolves them (relative paths against the YAML's
    folder, ``example-robot-data:`` in the installed package); a file that cannot be
    resolved is left out (the job then fails with the loader's message)."""
    from ..robot.urdf import find_urdf

    read = _robot_yaml(robot)
    if read is None:
        return {}
    data, folder = read
    out = {}
    for key in ROBOT_FILE_KEYS:
        if isinstance(data.get(key), str):
            try:
                out[key] = find_urdf(data[key], folder, key).resolve()
            except (InvalidConfig, OSError):
                pass
    return out


def _robot_content(path: Path, data: bytes) -> bytes:
    """The robot YAML ``data`` (of ``path``) as shipped to a worker: unchanged when its
    URDF and SRDF are bundled or absolute, else with them named by absolute path (the
    worker's copy lies in a temporary folder, where a relative path would not resolve)."""
    from ..robot.urdf import URDF_PREFIX

    read = _robot_yaml(path)
    if read is None:
        return data
    mapping, _ = read
    files = robot_files(path)
    relative = [
        key
        for key in files
        if not mapping[key].startswith(URDF_PREFIX) and not Path(mapping[key]).is_absolute()
    ]
    if not relative:
        return data
    mapping = {**mapping, **{key: str(files[key]) for key in relative}}
    return yaml.safe_dump(mapping, sort_keys=False).encode()


def read_inputs(job: Job) -> dict[str, InputFile]:
    """Every input of ``job`` with its bytes and digest, by role."""
    out = {}
    for role, path in job.input_files():
        content, digest = _read(path)
        if role == "robot" and isinstance(content, bytes):
            content = _robot_content(path, content)
        out[role] = InputFile(role, path, content, digest)
    return out


def _sha256_file(path: Path) -> str:
    try:
        return hashlib.sha256(path.read_bytes()).hexdigest()
    except OSError:
        return "unreadable"


def job_hash(job: Job, inputs: dict[str, InputFile], version: str | None = None) -> str:
    """The content hash of ``job`` (hex sha256); see the module docstring."""
    robots = importlib.resources.files("planner.robots")
    bundled = {"tools.yaml": hashlib.sha256((robots / "tools.yaml").read_bytes()).hexdigest()}
    name = DEFAULT_ROBOT if job.robot is None else str(job.robot)
    if name in bundled_robots():  # a bundled robot by name: hash the file it names
        bundled[f"{name}.yaml"] = hashlib.sha256((robots / f"{name}.yaml").read_bytes()).hexdigest()
    doc = {
        "cleanplan": cleanplan_version() if version is None else version,
        "bundled": bundled,
        "options": job.options(),
        "inputs": {r: [f.path.name, f.sha256] for r, f in sorted(inputs.items())},
        "robot_files": {k: _sha256_file(p) for k, p in sorted(robot_files(job.robot).items())},
    }
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()


def _json(path: Path) -> dict | None:
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError, RecursionError):
        return None
    return data if isinstance(data, dict) else None


def read_manifest(outdir: Path, job_id: str) -> dict | None:
    """The manifest of a complete job folder, or ``None`` when absent or unreadable."""
    return _json(Path(outdir) / job_id / MANIFEST)


def read_complete(outdir: Path, job_id: str) -> dict | None:
    """The manifest of a complete job folder: :func:`read_manifest` (of this job, in the
    batch's format), and every output it lists present with the sha256 it records;
    ``None`` otherwise. (Other files in the folder do not matter here: a complete job is
    skipped, its folder untouched.)"""
    folder = Path(outdir) / job_id
    manifest = read_manifest(outdir, job_id)
    if folder.is_symlink() or _manifest_names(manifest, job_id) is None:
        return None
    outputs = manifest["outputs"]
    for name, digest in outputs.items():
        try:
            data = (folder / name).read_bytes()
        except OSError:
            return None
        if hashlib.sha256(data).hexdigest() != digest:
            return None
    return manifest


def _plain_file(path: Path) -> bool:
    return path.is_file() and not path.is_symlink()


def _plain_name(name: object) -> bool:
    return isinstance(name, str) and name not in ("", ".", "..") and "/" not in name


def _manifest_names(manifest: dict | None, job_id: str) -> set[str] | None:
    """The names a batch-written folder of ``job_id`` may hold, or ``None`` when
    ``manifest`` is not such a folder's."""
    if (
        manifest is None
        or manifest.get("format") != MANIFEST_FORMAT
        or manifest.get("id") != job_id
        or not isinstance(manifest.get("outputs"), dict)
        or not all(_plain_name(n) for n in manifest["outputs"])
    ):
        return None
    return set(manifest["outputs"]) | {MANIFEST}


def foreign_entries(folder: Path, job_id: str) -> list[str]:
    """The entries of ``folder`` (``OUTDIR/<job_id>``, a real folder) that the batch did
    not write for that job, sorted; empty when it may be replaced (:func:`is_batch_folder`)."""
    folder = Path(folder)
    entries = sorted(folder.iterdir())
    if not entries:
        return []  # nothing to lose
    names = _manifest_names(_json(folder / MANIFEST), job_id)
    if names is None:
        return [p.name for p in entries]
    return [p.name for p in entries if p.name not in names or not _plain_file(p)]


def is_batch_folder(folder: Path, job_id: str) -> bool:
    """Whether ``folder`` (``OUTDIR/<job_id>``) is one the batch wrote for that job, and so
    may be replaced: a real folder (not a link) that is empty or holds only regular files,
    its ``job.json`` (format :data:`MANIFEST_FORMAT`, this job's id) and outputs that the
    manifest lists (some may be missing)."""
    folder = Path(folder)
    if folder.is_symlink() or not folder.is_dir():
        return False
    try:
        return not foreign_entries(folder, job_id)
    except OSError:
        return False


def read_failed(outdir: Path, job_id: str) -> dict | None:
    """The record of a failed job, or ``None``."""
    return _json(Path(outdir) / FAILED_DIR / f"{job_id}.json")


def write_failed(outdir: Path, job_id: str, record: dict[str, Any]) -> None:
    """Write the record of a failed job atomically."""
    text = json.dumps(record, indent=2, sort_keys=True) + "\n"
    write_text_atomic(Path(outdir) / FAILED_DIR / f"{job_id}.json", text)


def clear_failed(outdir: Path, job_id: str) -> None:
    """Remove a failed job's record (after it succeeded)."""
    try:
        os.unlink(Path(outdir) / FAILED_DIR / f"{job_id}.json")
    except FileNotFoundError:
        pass


def clean_stale(outdir: Path) -> list[str]:
    """Delete folders a killed batch left half-built (``.tmp-*``) or half-replaced (``.old-*``).

    Only a real folder named as the batch names them (:data:`STALE_NAME`) and holding
    nothing but regular files is removed; anything else of that prefix is left alone.

    Returns:
        The names removed.
    """
    removed = []
    for p in sorted(Path(outdir).iterdir()):
        if not STALE_NAME.match(p.name) or p.is_symlink() or not p.is_dir():
            continue
        try:
            if not all(_plain_file(f) for f in p.iterdir()):
                continue
        except OSError:
            continue
        shutil.rmtree(p, ignore_errors=True)
        removed.append(p.name)
    return removed
