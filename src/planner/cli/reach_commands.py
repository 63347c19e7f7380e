"""``cleanplan reach``: what the robot reaches on a surface, and base poses that cover it.

Heavy modules are imported inside the command, so that ``cleanplan --help`` stays fast.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from .errors import EXIT_OK, UsageError
from .files import final_path, writing
from .output import eprint, write_json_stdout

#: A reach map of more grid points than this announces itself on stderr before it starts
#: (about 3 s of work at ~7000 points/s) [-].
PROGRESS_POINTS = 20_000


def _announce(args: argparse.Namespace) -> None:
    """One line on stderr before a long map: how many points and roughly how long."""
    import math

    from extraction import load_surface

    try:
        L, W = load_surface(args.surface).size
        n = math.floor(L / args.resolution + 1e-9) * math.floor(W / args.resolution + 1e-9)
    except Exception:  # noqa: BLE001 - the command itself reports a bad surface or resolution
        return
    from ..reach.grid import MAX_GRID_POINTS

    if PROGRESS_POINTS < n <= MAX_GRID_POINTS:  # more is refused, in one line
        eprint(f"cleanplan reach: mapping {n} grid points at {args.resolution:g} m ...")
    if getattr(args, "plan_bases", False) and n <= MAX_GRID_POINTS:
        # a map per candidate base pose: 35-55 s in silence on a 3 x 2 m table or a wall
        eprint(
            "cleanplan reach: then choosing base poses (a reach map per candidate pose around "
            "the surface; up to a minute on a large one) ..."
        )


def cmd_reach(args: argparse.Namespace) -> int:
    from extraction.io_atomic import write_text_atomic

    from ..reach import run_reach

    torso: float | str | None = None
    if args.torso is not None:
        if args.torso == "auto":
            torso = "auto"
        else:
            try:
                torso = float(args.torso)
            except ValueError:
                raise UsageError(
                    f"--torso expects a height [m] or 'auto', got {args.torso!r}"
                ) from None
    _announce(args)
    result = run_reach(
        args.surface,
        robot=args.robot,
        tool=args.tool,
        resolution=args.resolution,
        base=args.base,
        torso=torso,
        plan_bases=args.plan_bases,
    )
    if args.figure:
        from ..reach.figure import figure_reach

        with writing(args, "figure"):
            figure_reach(result, args.figure)
    with writing(args, "output"):
        write_text_atomic(
            Path(args.output), json.dumps(result.to_dict(), indent=1, sort_keys=True) + "\n"
        )
    write_json_stdout({"reach": final_path(args, "output"), **result.summary()})
    bases = result.bases
    if bases is not None and len(bases.uncovered):
        # a result, not an error (exit 0), but not one to miss in the JSON
        total = len(bases.points)
        if not len(bases.poses):
            eprint(
                f"cleanplan reach: no base pose reaches any of the surface's {total} points; "
                "the surface is out of this robot's reach from every candidate base pose"
            )
        else:
            eprint(
                f"cleanplan reach: the {len(bases.poses)} base poses leave "
                f"{len(bases.uncovered)} of {total} points unreached (the figure marks them)"
            )
    return EXIT_OK
