"""Where the command line writes: results to stdout, messages and progress to stderr."""

from __future__ import annotations

import json
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any


def eprint(*args: Any) -> None:
    """Print a message, progress line or warning to stderr (nothing when its reader has
    gone: a closed pipe does not turn a command's result into an error)."""
    try:
        print(*args, file=sys.stderr, flush=True)
    except (BrokenPipeError, ValueError):
        pass


def write_json_stdout(data: Any) -> None:
    """Write a command's result to stdout as indented JSON with sorted keys."""
    sys.stdout.write(json.dumps(data, indent=2, sort_keys=True) + "\n")


@contextmanager
def quiet_warnings() -> Iterator[None]:
    """Run a command with Python warnings turned into nothing on stderr: every problem of
    the input is an error with an exit code, and library warnings (e.g. numpy's on huge
    values) are not messages for the user. ``PYTHONWARNINGS`` still shows them."""
    import os
    import warnings

    with warnings.catch_warnings():
        if not os.environ.get("PYTHONWARNINGS"):
            warnings.simplefilter("ignore")
        yield
