"""Whether Ctrl-C (SIGINT) or SIGTERM arrived during a command, even where a library
swallowed it.

Python raises :class:`KeyboardInterrupt` in the main thread at a SIGINT, but a library
caught in the middle of its work can swallow it (a loop that retries) or turn it into
an error of its own (the viewer's mesh loading and web server, measured: 3 in 10 early
Ctrl-Cs went unheeded, one became a TypeError). The CLI installs :func:`on_sigint`, which
records the signal before raising, so that a command can tell an interrupted run
(:func:`interrupted`, :func:`raise_if_interrupted`) from a bug. The CLI's SIGTERM handler
records its signal the same way (:func:`record_terminated`, :func:`terminated`): an
exception raised in a weakref callback is only printed by Python ("Exception ignored
in ..."), and one raised in a library's cleanup may come out as its own error (a demo
stopped by SIGTERM ran to its end and exited 0, another exited 1 with "Invalid bounding
box").
"""

from __future__ import annotations

import threading

_INTERRUPTED = threading.Event()
_TERMINATED = threading.Event()


def on_sigint(signum: int, frame: object) -> None:
    """A SIGINT handler: record the interrupt, then raise it as Python's default does."""
    _INTERRUPTED.set()
    raise KeyboardInterrupt


def interrupted() -> bool:
    """True when a SIGINT arrived since :func:`reset`."""
    return _INTERRUPTED.is_set()


def reset() -> None:
    """Forget an earlier interrupt or SIGTERM (a command starts)."""
    _INTERRUPTED.clear()
    _TERMINATED.clear()


def record_terminated() -> None:
    """Record that SIGTERM arrived (the CLI's handler, before it raises)."""
    _TERMINATED.set()


def terminated() -> bool:
    """True when a SIGTERM arrived since :func:`reset`."""
    return _TERMINATED.is_set()


def raise_if_interrupted() -> None:
    """Raise :class:`KeyboardInterrupt` when a SIGINT arrived and was swallowed."""
    if _INTERRUPTED.is_set():
        raise KeyboardInterrupt
