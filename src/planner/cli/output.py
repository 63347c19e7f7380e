"""Where the command line writes: results to stdout, messages and progress to stderr."""

from __future__ import annotations

import json
import sys
from typing import Any


def eprint(*args: Any) -> None:
    """Print a message, progress line or warning to stderr."""
    print(*args, file=sys.stderr)


def write_json_stdout(data: Any) -> None:
    """Write a command's result to stdout as indented JSON with sorted keys."""
    sys.stdout.write(json.dumps(data, indent=2, sort_keys=True) + "\n")
