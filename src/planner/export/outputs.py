"""New output files and folders, written whole or not at all.

An output is built inside a temporary folder next to it, under its final name (a ROS 2
bag's ``metadata.yaml`` names its storage file after the folder), then renamed into
place; the temporary folder is removed whatever happens. An existing output (a file, a
folder, a device, a FIFO, a link) is refused, never overwritten, and the output's folder
must exist, as for every other command's outputs (none is created).
"""

from __future__ import annotations

import os
import shutil
import sqlite3
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from extraction.io_atomic import hidden_prefix, probe_folder

from ..errors import InvalidConfig

__all__ = ["check_new_output", "staged_output"]


def check_new_output(path: Path, option: str | None = None) -> None:
    """Refuse an output that exists (whatever it is: file, folder, device, FIFO, link), or
    whose folder does not exist, is a file or cannot be written in.

    Args:
        path: the output.
        option: the option that named it (``--goal``), for the message.

    Raises:
        InvalidConfig: naming the option and the path.
    """
    path = Path(path)
    source = f"{option} {path}" if option else str(path)
    if path.exists() or path.is_symlink():
        raise InvalidConfig("the output exists; remove it or choose another name", source=source)
    folder = path.parent
    if not folder.is_dir():
        for parent in path.parents:
            if parent.exists():
                if not parent.is_dir():
                    raise InvalidConfig(f"'{parent}' is not a folder", source=source)
                break
        raise InvalidConfig(f"folder '{folder}' does not exist", source=source)
    problem = probe_folder(path)
    if problem is not None:
        raise InvalidConfig(f"cannot write in '{folder}': {problem}", source=source)


def _cannot_write(source: str, exc: BaseException) -> InvalidConfig:
    """The error of an output that could not be written (no room on the device, over
    quota, a read-only file system, no permission, sqlite's "database or disk is full")."""
    reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
    return InvalidConfig(f"cannot write it: {reason} (nothing written)", source=source)


@contextmanager
def staged_output(path: Path, option: str | None = None) -> Iterator[Path]:
    """A path at which to build ``path``; moved into place when the block ends without
    an error.

    Args:
        path: the output.
        option: the option that named it (``--ros2-bag``), for messages.

    Raises:
        InvalidConfig: the output exists, or its folder does not exist or cannot be
            written, or writing it failed (an ``OSError`` or an ``sqlite3`` storage error
            in the block), naming the option and the path; nothing is left behind.
    """
    path = Path(path)
    source = f"{option} {path}" if option else str(path)
    check_new_output(path, option)
    try:
        folder = Path(tempfile.mkdtemp(prefix=hidden_prefix(path), suffix=".tmp", dir=path.parent))
    except OSError as exc:
        raise _cannot_write(source, exc) from None
    try:
        staged = folder / path.name
        try:
            yield staged
        except (OSError, sqlite3.OperationalError, sqlite3.DatabaseError) as exc:
            raise _cannot_write(source, exc) from None
        if path.exists() or path.is_symlink():
            raise InvalidConfig("the output appeared while it was written", source=source)
        try:
            os.rename(staged, path)
        except OSError as exc:
            raise _cannot_write(source, exc) from None
    finally:
        shutil.rmtree(folder, ignore_errors=True)
