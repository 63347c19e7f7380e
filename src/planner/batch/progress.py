"""Progress of a batch on stderr.

On a terminal: one line redrawn with ``\\r``: a bar, done, failed, remaining and the
estimated time left. Elsewhere (a log file, CI): one plain line per finished job,
``[3/12] job-id ok 1.2 s``, and failures with their message.
"""

from __future__ import annotations

import shutil
import sys
import time
from typing import TextIO

__all__ = ["Progress"]

#: Width of the bar on a terminal [characters].
BAR_WIDTH = 24
#: Terminal width assumed when it cannot be read [characters].
DEFAULT_COLUMNS = 100


def _clock(seconds: float) -> str:
    s = int(round(seconds))
    return (
        f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}" if s >= 3600 else f"{s // 60}:{s % 60:02d}"
    )


class Progress:
    """Reports finished jobs.

    Args:
        total: the number of jobs in the batch.
        stream: where to write (default ``sys.stderr``); ``None`` writes nothing.
        tty: redraw one line (``True``) or print plain lines (``False``); default: whether
            ``stream`` is a terminal.
        clock: the time source [s] (for tests).
    """

    def __init__(
        self,
        total: int,
        stream: TextIO | None = sys.stderr,
        *,
        tty: bool | None = None,
        clock: object = time.monotonic,
    ) -> None:
        self.total = total
        self.stream = stream
        self.tty = bool(tty if tty is not None else stream is not None and _isatty(stream))
        self._clock = clock
        self._start = clock()  # type: ignore[operator]
        self.done = 0
        self.failed = 0
        self._ran = 0
        self._drawn = False

    def header(self, text: str) -> None:
        """A line before the first job (what runs where)."""
        self._write(text + "\n")

    def update(
        self, job_id: str, status: str, seconds: float | None, error: str = "", *, ran: bool = True
    ) -> None:
        """One job finished (``ran=False``: taken from a previous run)."""
        self.done += 1
        self._ran += int(ran)
        if status not in ("ok", "skipped"):
            self.failed += 1
        if self.tty:
            if status not in ("ok", "skipped"):
                self._clear()
                self._write(f"{job_id}: {status}: {error}\n")
            self._draw()
            return
        took = "" if seconds is None or not ran else f" {seconds:.1f} s"
        line = f"[{self.done}/{self.total}] {job_id} {status}{took}"
        if error and status not in ("ok", "skipped"):
            line += f": {error}"
        self._write(line + "\n")

    def eta(self) -> float | None:
        """Estimated time until the last job finishes [s], or ``None`` before any job ran.

        The elapsed time per job that ran (not taken from a previous run) is the measured
        throughput, so it already accounts for jobs running in parallel.
        """
        if self._ran == 0:
            return None
        elapsed = self._clock() - self._start  # type: ignore[operator]
        return elapsed / self._ran * (self.total - self.done)

    def line(self) -> str:
        """The terminal line."""
        frac = self.done / self.total if self.total else 1.0
        filled = int(round(frac * BAR_WIDTH))
        bar = "#" * filled + "-" * (BAR_WIDTH - filled)
        eta = self.eta()
        left = self.total - self.done
        text = (
            f"[{bar}] {self.done}/{self.total} done, {self.failed} failed, {left} remaining"
            f", ETA {'?' if eta is None else _clock(eta)}"
        )
        columns = shutil.get_terminal_size((DEFAULT_COLUMNS, 20)).columns
        return text[: max(10, columns - 1)]

    def finish(self) -> None:
        """End the terminal line."""
        if self.tty and self._drawn:
            self._write("\n")
            self._drawn = False

    def _draw(self) -> None:
        self._write("\r" + self.line() + "\x1b[K")
        self._drawn = True

    def _clear(self) -> None:
        if self._drawn:
            self._write("\r\x1b[K")

    def _write(self, text: str) -> None:
        if self.stream is not None:
            try:
                self.stream.write(text)
                self.stream.flush()
            except (BrokenPipeError, ValueError):
                # the reader went away (`2>&1 | head`) or closed the stream: progress that
                # cannot be delivered does not stop the batch; the summary still is written
                self.stream = None


def _isatty(stream: TextIO) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False
