"""The files of one command: every output checked before any work, all written at the end.

A command's outputs (``-o``, ``--figure``, ``--csv``) are validated before the command
starts: each must be a non-empty path to a file (not a folder) in an existing folder that
we can create files in, none may be one of the command's inputs, no two may be the same
file, and a figure must end in ``.png`` (the figures are PNG). An output that already
exists must be a regular file: a device (``/dev/null``), a FIFO, a socket or any symbolic
link is refused, since the final rename would replace the node or the link itself (a
link is refused even when it points at a regular file: the rename would replace the
link, not the file it names, and resolving it first would leave a window in which it
could be changed). Each output is then
*staged*: the command writes to a hidden temporary file beside it (same folder, same
suffix), and only when the whole command has succeeded are all of them renamed into
place. A command that fails leaves no output behind, and never overwrites one of its
inputs.

Batch and demo write output *folders* and have their own atomic writes; they are not
staged here.
"""

from __future__ import annotations

import argparse
import errno
import os
import stat
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from extraction.io_atomic import hidden_prefix

from .errors import UsageError

#: Output options of the file-writing commands: argparse dest -> the option as typed.
OUTPUT_OPTIONS = {"output": "-o/--output", "figure": "--figure", "csv": "--csv"}
#: Input options (dest -> option): any existing file among them may not be an output.
INPUT_OPTIONS = {
    "demo": "DEMO",
    "pattern": "PATTERN",
    "input": "INPUT",
    "plan": "PLAN",
    "surface": "--surface",
    "robot": "--robot",
    "bag": "--bag",
}
#: Commands whose outputs are staged (batch and demo write folders of their own).
STAGED_COMMANDS = frozenset({"extract", "synthesize", "score", "plan", "check", "reach"})
#: The figure format every ``--figure`` writes.
FIGURE_SUFFIX = ".png"
#: errno values that only a write gives (no room, over quota, file too large): raised by
#: ``write()`` and ``fsync()`` without a file name, they concern an output.
WRITE_ERRNOS = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EFBIG})


def cannot_write(where: str, exc: BaseException, left: str = "nothing written") -> str:
    """The message of an output that could not be written: ``where`` (the option and the
    path), the system's reason and what is left (``left``)."""
    reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
    return f"{where}: cannot write it: {reason} ({left})"


def _same_file(a: Path, b: Path) -> bool:
    """True when a and b name one file (by real path, or by inode when both exist)."""
    if os.path.realpath(a) == os.path.realpath(b):
        return True
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return False


def _inside(path: Path, folder: Path) -> bool:
    """True when ``path`` (a file that may not exist yet) lies in ``folder`` or below."""
    try:
        return Path(os.path.realpath(path.parent)).is_relative_to(os.path.realpath(folder))
    except OSError:
        return False


def input_files(option: str, path: Path, *, robot: bool = False) -> list[tuple[str, Path]]:
    """What an existing input ``path`` given as ``option`` protects from being an output:
    (label, file or folder) pairs. A ROS 2 bag (its folder, or a storage file beside its
    ``metadata.yaml``) is its whole folder: an output anywhere in it would corrupt the
    recording. A robot YAML (``--robot``) also names its URDF and SRDF (when they can be
    found; a robot file that cannot be read is refused later, with its own message)."""
    files = [(option, path)]
    if path.is_dir():  # a bag folder of links: the folders of the files they name too
        for entry in sorted(path.iterdir()):
            if entry.is_symlink() and entry.resolve().parent != path.resolve():
                files.append((f"{option} ({entry.name} links into)", entry.resolve().parent))
    storage = path.suffix.lower() in (".db3", ".mcap") or path.name == "metadata.yaml"
    if path.is_file() and storage and (path.parent / "metadata.yaml").is_file():
        files.append((f"{option} folder", path.parent))
    if (robot or option == "--robot") and path.is_file():
        files += [(f"{option}'s {key}", ref) for key, ref in _robot_references(path)]
    return files


def _bundled_inputs(args: argparse.Namespace) -> dict[str, Path]:
    """The installed files a command reads without naming them: the bundled robot's YAML
    (``--robot`` a bundled name, or none: the default) with its URDF and SRDF, and the
    tools file (an output there broke every later run: found by a review)."""
    from importlib import resources

    from planner.robot import bundled_robots
    from planner.robot.description import DEFAULT_ROBOT

    files: dict[str, Path] = {}
    try:
        shipped = resources.files("planner.robots")
        files["the bundled tools.yaml"] = Path(str(shipped / "tools.yaml"))
        if hasattr(args, "robot"):
            name = DEFAULT_ROBOT if args.robot is None else str(args.robot)
            if name in bundled_robots():
                yaml_path = Path(str(shipped / f"{name}.yaml"))
                files.update(input_files(f"the bundled robot {name}", yaml_path, robot=True))
    except Exception:  # noqa: BLE001 - a lookup for the output check only
        return {}
    return {label: path for label, path in files.items() if path.exists()}


def _robot_references(path: Path) -> list[tuple[str, Path]]:
    """(key, file) of the URDF and SRDF a robot YAML names, each found as the robot loader
    finds it (:func:`~planner.robot.description.robot_source`'s folder: the real one of a
    symlinked YAML; :func:`~planner.robot.find_urdf`); [] when the file cannot be read,
    a key when it cannot be found (the command refuses them later, with its own message)."""
    from extraction.io_yaml import load_yaml
    from planner.robot import find_urdf
    from planner.robot.description import robot_source

    try:
        _, text, folder = robot_source(path)
        data = load_yaml(text)
    except Exception:  # noqa: BLE001 - any unreadable file (deep nesting: RecursionError)
        return []
    refs = []
    for key in ("urdf", "srdf"):
        spec = data.get(key) if isinstance(data, dict) else None
        if isinstance(spec, str) and spec:
            try:
                refs.append((key, find_urdf(spec, folder, key)))
            except Exception:  # noqa: BLE001 - not found: the loader says so later
                continue
    return refs


def _not_a_regular_file(path: Path) -> str | None:
    """Why an existing ``path`` may not be replaced by an output, or ``None`` (it does not
    exist, or it is a regular file, not a link)."""
    try:
        mode = os.lstat(path).st_mode
    except FileNotFoundError:
        return None
    except OSError as exc:
        return f"cannot be inspected: {exc.strerror or exc}"
    if stat.S_ISLNK(mode):
        return "is a symbolic link; give the path of a regular file (the link would be replaced)"
    if stat.S_ISREG(mode):
        return None
    kind = (
        "a device"
        if stat.S_ISCHR(mode) or stat.S_ISBLK(mode)
        else "a FIFO"
        if stat.S_ISFIFO(mode)
        else "a socket"
        if stat.S_ISSOCK(mode)
        else "not a regular file"
    )
    return f"is {kind}, not a regular file; give a file name (it would be replaced)"


class StagedOutputs:
    """The outputs of one command run: validated paths and their temporary stand-ins."""

    def __init__(self) -> None:
        #: dest -> (final path, temporary path)
        self.files: dict[str, tuple[Path, Path]] = {}

    def stage(self, dest: str, option: str, text: str, inputs: dict[str, Path]) -> Path:
        """Validate one output path and create its temporary file; return that file."""
        if not text.strip():
            raise UsageError(f"{option}: empty path; give a file name")
        final = Path(text)
        if final.is_dir() or text.endswith(("/", os.sep)):
            raise UsageError(f"{option} {text}: is a folder; give a file name")
        refusal = _not_a_regular_file(final)
        if refusal:
            raise UsageError(f"{option} {text}: {refusal}")
        if dest == "figure" and final.suffix.lower() != FIGURE_SUFFIX:
            raise UsageError(
                f"--figure {text}: unknown figure type {final.suffix or '(none)'!r}; "
                f"figures are PNG: give a name ending in {FIGURE_SUFFIX}"
            )
        for in_opt, in_path in inputs.items():
            if _same_file(final, in_path):
                raise UsageError(f"{option} {text}: is the input {in_opt}; it would be overwritten")
            if in_path.is_dir() and _inside(final, in_path):
                raise UsageError(
                    f"{option} {text}: is inside the input {in_opt} ({in_path}); it would "
                    "change it: write it elsewhere"
                )
        for other, (other_final, _) in self.files.items():
            if _same_file(final, other_final):
                raise UsageError(
                    f"{option} {text}: is also {OUTPUT_OPTIONS[other]}; give two different files"
                )
        folder = final.parent
        if not folder.is_dir():
            raise UsageError(f"{option} {text}: folder {str(folder)!r} does not exist")
        try:
            fd, tmp = tempfile.mkstemp(
                prefix=hidden_prefix(final), suffix=f".part{final.suffix}", dir=folder
            )
        except OSError as exc:
            raise UsageError(
                f"{option} {text}: cannot write in {str(folder)!r}: {exc.strerror or exc}"
            ) from None
        os.close(fd)
        # made only to prove the folder writable and to draw a free name: the command
        # creates it when it writes (a run killed with SIGKILL while planning leaves
        # nothing behind; a kill during the write itself can still leave it)
        os.unlink(tmp)
        self.files[dest] = (final, Path(tmp))
        return Path(tmp)

    def commit(self) -> None:
        """Move every output written into place (those the command did not write: dropped).

        Raises:
            UsageError: an output became a device, FIFO, socket or link while the command
                ran (checked for all before any is moved).
        """
        for dest, (final, _) in self.files.items():
            refusal = _not_a_regular_file(final)
            if refusal:
                raise UsageError(f"{OUTPUT_OPTIONS[dest]} {final}: {refusal}")
        for final, tmp in self.files.values():
            if tmp.exists() and tmp.stat().st_size > 0:
                os.replace(tmp, final)
            else:
                tmp.unlink(missing_ok=True)
        self.files.clear()

    def discard(self) -> None:
        """Remove every temporary file (the command failed)."""
        for _, tmp in self.files.values():
            tmp.unlink(missing_ok=True)
        self.files.clear()


def final_path(args: argparse.Namespace, dest: str) -> str:
    """The path the user gave for output ``dest`` (the command writes a staged stand-in)."""
    finals = getattr(args, "_final_outputs", {})
    return finals.get(dest, getattr(args, dest))


@contextmanager
def writing(args: argparse.Namespace, dest: str) -> Iterator[None]:
    """Write output ``dest`` in the block: a failing write (no room on the device, over
    quota, a read-only file system, no permission, ...) is a usage error naming the
    option and the path the user gave, not an internal error.

    Raises:
        UsageError: an ``OSError`` was raised in the block.
    """
    try:
        yield
    except OSError as exc:
        where = f"{OUTPUT_OPTIONS[dest]} {final_path(args, dest)}"
        raise UsageError(cannot_write(where, exc)) from None


@contextmanager
def staged_outputs(args: argparse.Namespace) -> Iterator[None]:
    """Validate and stage the outputs in ``args`` (replacing them by temporary files), and
    commit them when the body returns normally; discard them otherwise.

    Raises:
        UsageError: an output path is empty, a folder, a device, FIFO, socket or symbolic
            link, in a missing or read-only folder, an input of the command, the same as
            another output, or a figure not ending in ``.png`` (all checked before any
            work); or an output could not be written for want of room (``WRITE_ERRNOS``,
            naming every output when the write was not made in :func:`writing`).
    """
    if args.command not in STAGED_COMMANDS:
        yield
        return
    inputs: dict[str, Path] = {}
    for dest, option in INPUT_OPTIONS.items():
        value = getattr(args, dest, None)
        if isinstance(value, str) and value and Path(value).exists():
            inputs.update(input_files(option, Path(value)))
    inputs.update(_bundled_inputs(args))
    outputs = StagedOutputs()
    finals: dict[str, str] = {}
    try:
        for dest, option in OUTPUT_OPTIONS.items():
            value = getattr(args, dest, None)
            if value is None:
                continue
            tmp = outputs.stage(dest, option, value, inputs)
            finals[dest] = value
            setattr(args, dest, str(tmp))
        args._final_outputs = finals
        try:
            yield
        except OSError as exc:  # a write not wrapped in writing(): every output named
            if exc.filename is not None or exc.errno not in WRITE_ERRNOS or not finals:
                raise
            where = ", ".join(f"{OUTPUT_OPTIONS[d]} {v}" for d, v in finals.items())
            raise UsageError(cannot_write(where, exc)) from None
        try:
            outputs.commit()
        except OSError as exc:
            raise UsageError(cannot_write(", ".join(finals.values()), exc)) from None
    finally:
        outputs.discard()
        for dest, value in finals.items():
            setattr(args, dest, value)


#: Commands whose ``-o`` names an output *folder*.
FOLDER_COMMANDS = frozenset({"batch", "demo"})
_POSITIONALS = {"demo", "pattern", "input", "plan", "jobs"}


def _option_name(dest: str) -> str:
    if dest in OUTPUT_OPTIONS:
        return OUTPUT_OPTIONS[dest]
    return dest.upper() if dest in _POSITIONALS else f"--{dest.replace('_', '-')}"


def refuse_empty_values(args: argparse.Namespace) -> None:
    """An option given as '' is an error, never "absent"; a batch or demo output folder
    must not be an existing file.

    Raises:
        UsageError: naming the option.
    """
    for dest, value in sorted(vars(args).items()):
        if isinstance(value, str) and not value.strip() and not dest.startswith("_"):
            raise UsageError(f"{_option_name(dest)}: empty value")
    if args.command in FOLDER_COMMANDS and getattr(args, "output", None):
        out = Path(args.output)
        if out.exists() and not out.is_dir():
            what = "a file" if out.is_file() else "not a folder (a device, FIFO or socket)"
            raise UsageError(f"-o/--output {args.output}: is {what}; give a folder")
