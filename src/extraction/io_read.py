"""Why an input file could not be read, for a message that already names the file; and
a file's stamp, for caches that must see a file change."""

from __future__ import annotations

import os


def file_stamp(path: str | os.PathLike) -> tuple[int, int] | None:
    """(modification time [ns], size [bytes]) of a file, ``None`` when it cannot be
    stat'ed: part of a cache key, so that a process reads a changed file again."""
    try:
        st = os.stat(path)
    except OSError:
        return None
    return (st.st_mtime_ns, st.st_size)


def unreadable(exc: BaseException) -> str:
    """The reason of a failed read of an input file, without its path (the message's
    ``source`` names it): a folder given for a file, the system's reason of an
    ``OSError`` (``Permission denied``; not ``[Errno 13] Permission denied: 'x.yaml'``),
    or the decoder's error of a file that is not text."""
    if isinstance(exc, IsADirectoryError):
        return "is a folder, not a file"
    if isinstance(exc, OSError):
        return f"cannot read: {exc.strerror or exc}"
    return f"cannot read: {exc}"
