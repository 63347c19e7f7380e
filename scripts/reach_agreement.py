"""Measure the reach map's agreement with the planner's IK on random surfaces (issue 4).

Usage:
    python scripts/reach_agreement.py --surfaces 20 --seed 0 --resolution 0.04
    python scripts/reach_agreement.py --surfaces 3 --tool squeegee --json out.json

For each seeded random surface (``planner.reach.surfaces.random_surfaces``, base at the
origin) the reach map is computed with collision on; every reachable point is solved
again by ``planner.ik.solve_ik`` and every unreachable one by a multi-start point IK
(``--starts`` uniform starts). Prints one row per surface and the totals; progress goes
to stderr. Exit 0 when no reachable point fails the planner's IK and the false
"unreachable" rate over the unreachable verdicts is <= ``--max-rate``, else 1.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

from planner.reach import ReachParams
from planner.reach.agreement import (
    REFERENCE_ITERATIONS,
    REFERENCE_SEEDS,
    AgreementReport,
    SurfaceAgreement,
    measure_agreement,
)
from planner.reach.surfaces import random_surfaces
from planner.robot import load_robot
from planner.tools import get_tool

#: The issue's bound on the false "unreachable" rate [-].
MAX_FALSE_RATE = 0.01
HEADER = (
    f"{'#':>3} {'L x W [m]':>11} {'tilt':>5} {'N':>5} {'R':>5} {'U':>5} {'oor':>5} "
    f"{'jl':>4} {'col':>4} {'F':>3} {'F/U':>7} {'F/N':>7} {'ikF':>4} {'map s':>6} {'chk s':>6}"
)


def _row(i: int, s: SurfaceAgreement) -> str:
    tilt = math.degrees(math.acos(max(-1.0, min(1.0, s.surface.normal[2]))))
    L, W = s.surface.size
    r = s.reasons
    return (
        f"{i:>3} {f'{L:.2f} x {W:.2f}':>11} {tilt:>5.1f} {s.points:>5} {s.reachable:>5} "
        f"{s.unreachable:>5} {r['out_of_reach']:>5} {r['joint_limit']:>4} {r['collision']:>4} "
        f"{s.false_unreachable:>3} {s.false_rate_unreachable:>7.2%} "
        f"{s.false_rate_points:>7.2%} {s.ik_failed:>4} {s.map_seconds:>6.2f} "
        f"{s.check_seconds:>6.1f}"
    )


def _totals(rep: AgreementReport) -> str:
    fb = rep.false_by_reason()
    return "\n".join(
        [
            f"surfaces {len(rep.surfaces)}, tool {rep.tool}, resolution {rep.resolution} m, "
            f"reference {rep.seeds} starts x {rep.iterations} iterations",
            f"points {rep.points}, reachable {rep.reachable}, unreachable {rep.unreachable} "
            f"({rep.proved_far} proved out of reach by the chain bound)",
            f"reachable but planner IK failed: {rep.ik_failed} ("
            + ", ".join(f"{k} {v}" for k, v in rep.ik_failed_by().items())
            + ")",
            f"false unreachable: {rep.false_unreachable} "
            f"(out_of_reach {fb['out_of_reach']}, joint_limit {fb['joint_limit']}, "
            f"collision {fb['collision']})",
            f"false rate over unreachable verdicts: {rep.false_rate_unreachable:.3%}; "
            f"over all points: {rep.false_rate_points:.3%}",
            f"time: {rep.seconds:.1f} s",
        ]
    )


def _to_json(rep: AgreementReport) -> dict:
    return {
        "tool": rep.tool,
        "resolution": rep.resolution,
        "seeds": rep.seeds,
        "iterations": rep.iterations,
        "totals": {
            "points": rep.points,
            "reachable": rep.reachable,
            "unreachable": rep.unreachable,
            "false_unreachable": rep.false_unreachable,
            "false_by_reason": rep.false_by_reason(),
            "false_rate_unreachable": rep.false_rate_unreachable,
            "false_rate_points": rep.false_rate_points,
            "ik_failed": rep.ik_failed,
            "ik_failed_by": rep.ik_failed_by(),
            "proved_far": rep.proved_far,
        },
        "surfaces": [
            {
                "surface": s.surface.to_dict(),
                "shape": list(s.shape),
                "points": s.points,
                "reachable": s.reachable,
                "reasons": s.reasons,
                "false_unreachable": s.false_unreachable,
                "false_by_reason": s.false_by_reason,
                "false_points": list(s.false_points),
                "ik_failed_points": list(s.ik_failed_points),
                "ik_failed_by": s.ik_failed_by,
                "reference_collided": s.reference_collided,
                "proved_far": s.proved_far,
            }
            for s in rep.surfaces
        ],
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    ap.add_argument("--surfaces", type=int, default=20, help="random surfaces")
    ap.add_argument("--seed", type=int, default=0, help="seed of the surfaces and starts")
    ap.add_argument("--resolution", type=float, default=0.04, help="map grid spacing [m]")
    ap.add_argument("--tool", default="sponge")
    ap.add_argument("--torso", type=float, default=None, help="torso height [m]")
    ap.add_argument("--starts", type=int, default=REFERENCE_SEEDS, help="reference starts")
    ap.add_argument("--iterations", type=int, default=REFERENCE_ITERATIONS)
    ap.add_argument("--max-rate", type=float, default=MAX_FALSE_RATE)
    ap.add_argument(
        "--no-proof",
        action="store_true",
        help="run the starts even where the chain bound proves a point out of reach",
    )
    ap.add_argument("--json", type=Path, default=None, help="also write the report here")
    args = ap.parse_args(argv)

    robot = load_robot(torso=args.torso)
    tool = get_tool(args.tool)
    surfaces = random_surfaces(args.surfaces, args.seed)
    t0 = time.perf_counter()

    def progress(i: int, s: SurfaceAgreement) -> None:
        print(
            f"[{time.perf_counter() - t0:7.1f} s] surface {i + 1}/{len(surfaces)}: "
            f"{s.points} points, F {s.false_unreachable}, ikF {s.ik_failed}",
            file=sys.stderr,
            flush=True,
        )

    rep = measure_agreement(
        robot,
        tool,
        surfaces,
        ReachParams(resolution=args.resolution),
        seeds=args.starts,
        iterations=args.iterations,
        rng_seed=args.seed,
        prove_far=not args.no_proof,
        progress=progress,
    )
    print(HEADER)
    for i, s in enumerate(rep.surfaces):
        print(_row(i, s))
    print(_totals(rep))
    if args.json is not None:
        args.json.write_text(json.dumps(_to_json(rep), indent=1, sort_keys=True) + "\n")
    ok = rep.ik_failed == 0 and rep.false_rate_unreachable <= args.max_rate
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
