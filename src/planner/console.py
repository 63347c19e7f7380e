"""The ``cleanplan`` console script: :func:`planner.cli.main`, with a Ctrl-C during its
imports (about a second: numpy, scipy, Pinocchio) reported like one during a command (one
line, exit 130) instead of as a traceback."""

from __future__ import annotations

import sys


def run() -> int:
    """Import the command line and run it; returns the exit code."""
    try:
        from .cli import main
    except KeyboardInterrupt:
        sys.stderr.write("cleanplan: interrupted\n")
        return 130
    return main()
