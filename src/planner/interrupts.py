"""Whether Ctrl-C (SIGINT) arrived during a command, even where a library swallowed it.

Python raises :class:`KeyboardInterrupt` in the main thread at a SIGINT, but a library
caught in the middle of its work can swallow it (a loop that retries) or turn it into
an error of its own (the viewer's mesh loading and web server, measured: 3 in 10 early
Ctrl-Cs went unheeded, one became a TypeError). The CLI installs :func:`on_sigint`, which
records the signal before raising, so that a command can tell an interrupted run
(:func:`interrupted`, :func:`raise_if_interrupted`) from a bug.
"""

from __future__ import annotations

import threading

_INTERRUPTED = threading.Event()


def on_sigint(signum: int, frame: object) -> None:
    """A SIGINT handler: record the interrupt, then raise it as Python's default does."""
    _INTERRUPTED.set()
    raise KeyboardInterrupt


def interrupted() -> bool:
    """True when a SIGINT arrived since :func:`reset`."""
    return _INTERRUPTED.is_set()


def reset() -> None:
    """Forget an earlier interrupt (a command starts)."""
    _INTERRUPTED.clear()


def raise_if_interrupted() -> None:
    """Raise :class:`KeyboardInterrupt` when a SIGINT arrived and was swallowed."""
    if _INTERRUPTED.is_set():
        raise KeyboardInterrupt
