"""The ``cleanplan`` console script: :func:`planner.cli.main`, with a Ctrl-C or a SIGTERM
during its imports (about a second: numpy, scipy, Pinocchio) reported like one during a
command (one line, exit 130 or 143) instead of as a traceback or a silent exit."""

from __future__ import annotations

import os
import signal
import sys
import threading


def who(words: list[str] | None = None) -> str:
    """``cleanplan COMMAND`` as the command line ``words`` (default ``sys.argv[1:]``) name
    it, before the parser has read them (``cleanplan`` before a command)."""
    words = sys.argv[1:] if words is None else words
    first = str(words[0]) if words else ""
    return f"cleanplan {first}" if first.isalpha() else "cleanplan"


def _terminated_early(signum: int, frame: object) -> None:
    """A SIGTERM before :func:`planner.cli.main` installs its own handler: nothing is
    written yet, so one line and the exit code are all there is to do."""
    sys.stderr.write(f"{who()}: terminated\n")
    sys.stderr.flush()
    os._exit(128 + signum)


def run() -> int:
    """Import the command line and run it; returns the exit code."""
    main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _terminated_early) if main_thread else None
    try:
        try:
            from .cli import main
        except KeyboardInterrupt:
            sys.stderr.write(f"{who()}: interrupted\n")
            return 130
        return main()
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
