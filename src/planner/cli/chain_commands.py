"""``cleanplan batch`` and ``demo``: commands that run the whole chain.

batch plans every job of a jobs file (its exit code is the batch driver's: 0, or 5 when
some jobs failed); demo runs extract, synthesize, plan and check on a bundled sample.
Heavy modules are imported inside each command, so that ``cleanplan --help`` stays fast.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .errors import EXIT_INFEASIBLE, EXIT_OK
from .output import eprint


def cmd_batch(args: argparse.Namespace) -> int:
    from ..batch import run_cli

    return run_cli(
        args.jobs,
        args.output,
        workers=args.workers,
        scheduler=args.scheduler,
        retry_failed=args.retry_failed,
    )


def cmd_demo(args: argparse.Namespace) -> int:
    from ..demo import run_demo

    summary, failed = run_demo(Path(args.output), tool=args.tool, robot=args.robot, progress=eprint)
    sys.stdout.write(summary + "\n")
    if failed:
        eprint(
            f"cleanplan demo: {failed} plan(s) could not be made or fail their check (summary.md)"
        )
        return EXIT_INFEASIBLE
    return EXIT_OK
