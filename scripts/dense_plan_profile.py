#!/usr/bin/env python3
"""Where the dense plan's non-IK time goes: capture its timing inputs, profile them.

Usage::

    python scripts/dense_plan_profile.py [--tool sponge] [--step 0.0008] [--profile]
                                         [--repeat 5]

Plans the bench's dense problem (the sample pattern of ``--tool`` on the standard
0.35 x 0.30 m surface, tiled at ``--step`` [m]; scripts/bench.py's 'sponge dense' row),
keeps the inputs of its timing stage (``time_plan``'s arguments, hooks included), then
times ``time_plan`` alone ``--repeat`` times (CPU seconds, ``time.process_time``: min
and median), and with ``--profile`` prints its cProfile, sorted by cumulative time.
Nothing here is a target; scripts/bench.py holds those.
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import bench  # noqa: E402  (the standard problem and sample patterns)
import planner.pipeline as pipeline  # noqa: E402
from planner.pipeline import PlanOptions, get_robot, plan_pattern  # noqa: E402
from planner.tiling import TilingParams  # noqa: E402


def capture(tool: str, step: float | None):
    """Plan the problem; return (time_plan's positional args, its keyword args, the plan)."""
    seen = {}
    original = pipeline.time_plan

    def spy(*args, **kwargs):
        seen["args"] = (args, kwargs)
        return original(*args, **kwargs)

    options = PlanOptions(
        tool=None if tool == "sponge" else tool,
        tiling=TilingParams() if step is None else TilingParams(resample_step=step),
    )
    pipeline.time_plan = spy
    try:
        plan = plan_pattern(bench.sample_pattern(tool), bench.STANDARD_SURFACE, options)
    finally:
        pipeline.time_plan = original
    return (*seen["args"], plan)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--tool", default="sponge")
    ap.add_argument("--step", type=float, default=bench.DENSE_STEP, help="0 = standard tiling")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--profile", action="store_true")
    ap.add_argument("--sort", default="cumulative", help="cProfile sort key (e.g. tottime)")
    args = ap.parse_args(argv)
    get_robot()
    a, kw, plan = capture(args.tool, args.step or None)
    print(f"{len(plan.path)} waypoints; stages {plan.stage_seconds}")
    times = []
    for _ in range(args.repeat):
        t0 = time.process_time()
        pipeline.time_plan(*a, **kw)
        times.append(time.process_time() - t0)
    print(f"time_plan CPU: min {min(times):.3f} s, median {statistics.median(times):.3f} s")
    if args.profile:
        pr = cProfile.Profile()
        pr.enable()
        pipeline.time_plan(*a, **kw)
        pr.disable()
        pstats.Stats(pr).sort_stats(args.sort).print_stats(45)
    return 0


if __name__ == "__main__":
    sys.exit(main())
