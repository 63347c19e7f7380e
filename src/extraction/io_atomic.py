"""Atomic file writes: a failed run never leaves a half-written output.

Outputs are built in hidden temporary neighbours (:func:`hidden_prefix`) and renamed
into place; :func:`probe_folder` asks whether such a neighbour can be made.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

#: Characters of an output's name kept in its hidden temporary neighbours' names (with a
#: random part and a suffix they stay under the file system's 255-byte limit).
NAME_CUT = 80


def hidden_prefix(path: Path) -> str:
    """The name prefix of ``path``'s hidden temporary neighbours: ``.<name, cut>.``."""
    return f".{Path(path).name[:NAME_CUT]}."


def probe_folder(path: Path) -> str | None:
    """Why a new entry cannot be made beside ``path`` (in its existing folder), or None:
    a hidden folder is made there and removed."""
    try:
        probe = tempfile.mkdtemp(prefix=hidden_prefix(path), suffix=".probe", dir=Path(path).parent)
    except OSError as exc:
        return exc.strerror or str(exc)
    os.rmdir(probe)
    return None


def write_bytes_atomic(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file in the same folder and a rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=hidden_prefix(path), suffix=".tmp", dir=path.parent)
    try:
        os.chmod(tmp, 0o666 & ~_umask())
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def _umask() -> int:
    """The process umask (read by setting and restoring it)."""
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_text_atomic(path: Path, text: str) -> None:
    """Write UTF-8 ``text`` to ``path`` atomically."""
    write_bytes_atomic(path, text.encode("utf-8"))
