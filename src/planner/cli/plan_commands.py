"""``cleanplan plan`` and ``check``: a joint trajectory from a pattern, and its verification.

plan turns a pattern and a target surface into a PR2 joint trajectory (one base pose,
or several with ``--bases``); check replays a plan (a JSON file, or a bag written by
``cleanplan export`` with ``--bag``) independently and exits 4 when it fails.
Heavy modules are imported inside each command, so that ``cleanplan --help`` stays fast.
"""

from __future__ import annotations

import argparse
import json
import math
import shlex
import sys
from pathlib import Path
from typing import Any

from extraction.surface import yaw_refusal

from ..checks.tolerances import CheckTolerances
from ..errors import Infeasible
from .errors import EXIT_INFEASIBLE, EXIT_OK, UsageError
from .files import final_path, writing
from .output import eprint, write_json_stdout
from .settings import parse_plan_set, parse_set


def cmd_plan(args: argparse.Namespace) -> int:
    from extraction import load_pattern, load_surface

    from ..pipeline import PlanOptions, plan_pattern, write_plan

    groups = parse_plan_set(args.set or [], smooth=args.smooth)
    if args.smooth and "smoothing" not in groups:
        from ..ik.smoothing import SmoothingParams

        groups["smoothing"] = SmoothingParams()
    pattern = load_pattern(args.pattern)
    surface = load_surface(args.surface)
    options = PlanOptions(
        robot=args.robot,
        tool=args.tool,
        torso=args.torso,
        rate=args.rate,
        base_pose=parse_base(args.base) if args.base is not None else None,
        **groups,
    )
    progress = eprint if args.verbose else None
    if args.bases is not None:
        # several whole plans (tens of seconds): their steps go to stderr as they end
        return _plan_multi(args, pattern, surface, options, eprint)
    from ..errors import UnreachableWaypoint

    try:
        plan = plan_pattern(pattern, surface, options, progress=progress)
    except UnreachableWaypoint as exc:
        velocity = exc.bound == "velocity"  # not at the tracking's speed: its own advice
        hint = reach_hint(args, pattern, surface, options, velocity=velocity)
        raise Infeasible(f"{_one_line(exc)}; {hint}" if hint else _one_line(exc)) from None
    if args.figure:
        from ..figures import figure_plan

        with writing(args, "figure"):
            figure_plan(plan, args.figure)
    with writing(args, "output"):
        write_plan(plan, args.output)
    if args.csv:
        from ..trajectory import save_plan_csv

        with writing(args, "csv"):
            save_plan_csv(plan.trajectory, args.csv)
    write_json_stdout({"plan": final_path(args, "output"), **plan.summary()})
    return EXIT_OK


def _plan_multi(
    args: argparse.Namespace, pattern: Any, surface: Any, options: Any, progress: Any
) -> int:
    """``cleanplan plan --bases``: one trajectory per base pose, as a multi-segment plan."""
    from ..reach.multi import plan_multi, write_multi_plan

    if args.base is not None or args.csv:
        raise UsageError("--bases plans from several base poses: it takes neither --base nor --csv")
    bases = parse_bases(args.bases)
    multi = plan_multi(pattern, surface, options, bases=bases, progress=progress)
    if args.figure:
        from ..reach.figure import figure_multi

        with writing(args, "figure"):
            figure_multi(multi, args.figure)
    with writing(args, "output"):
        write_multi_plan(multi, args.output)
    write_json_stdout({"plan": final_path(args, "output"), **multi.summary()})
    gate = CheckTolerances().coverage_min
    if multi.coverage < gate:
        # a result, not an error (exit 0: a --bases plan is not gated), but not one to miss
        eprint(
            f"cleanplan plan: the {len(multi.segments)} segments cover {multi.coverage:.1%} of "
            f"the surface ({len(multi.unreached_points)} waypoints unreached), under the "
            f"check's coverage_min {gate:g}: cleanplan check will refuse the plan"
        )
    return EXIT_OK


#: Coarsest and finest spacing of the quick reach map behind the hint of an unreachable
#: surface [m], and the most points it solves [-] (~0.1 s with the robot loaded).
HINT_RESOLUTION = (0.03, 0.10)
HINT_MAX_POINTS = 400


def reach_hint(
    args: argparse.Namespace, pattern: Any, surface: Any, options: Any, *, velocity: bool = False
) -> str | None:
    """What part of ``surface`` is in reach (a quick reach map) and what to run; one line.

    ``velocity``: the waypoint was refused at the tracking's velocity bound; then the hint
    is given only when the map does not reach the whole surface (a waypoint out of reach
    meets that bound first on its way: a user advised a slower ``ik.reference_speed``
    then found the surface 24 % in reach), else None (the speed advice is the remedy)."""
    from ..pipeline import DEFAULT_TOOL
    from ..reach import run_reach

    tool = options.tool or DEFAULT_TOOL[pattern.tool_class]
    L, W = surface.size
    res = min(max(HINT_RESOLUTION[0], math.sqrt(L * W / HINT_MAX_POINTS)), HINT_RESOLUTION[1])
    where = "from this base"
    whole = known = False
    try:
        res = min(res, L, W)
        reach = run_reach(
            surface,
            robot=options.robot,
            tool=tool,
            resolution=res,
            base=None if options.base_pose is None else list(options.base_pose),
            torso=options.torso,
        )
        whole, known = reach.map.fraction >= 1.0, True
        where = f"{100 * reach.map.fraction:.0f} % of the surface is in reach {where} ({res:.2g} m reach map)"
    except Exception:  # noqa: BLE001 - the hint is optional; the error stays the planner's
        where = f"part of the surface is out of reach {where}"
    if velocity:
        if whole or not known:
            return None
        where = f"the waypoint may be out of reach rather than too fast: {where}"
    if whole:
        # the map's point IK reaches every point; the path-following IK, with its limits'
        # margin and its velocity bound along the strokes, does not: a map cannot show it
        return (
            f"{where}, but the tracking along the strokes is not: move the base or the "
            "surface so that the arm works farther from its joint limits (nearer the "
            "middle of its reach), or plan it from several base poses with 'cleanplan "
            "plan ... --bases auto'"
        )
    s = final_path(args, "surface") if getattr(args, "surface", None) else "S.yaml"
    # the robot, torso and base this plan used: the reach map run as printed is of them
    same = "".join(
        f" {flag} {shlex.quote(str(getattr(args, key)))}"
        for flag, key in (("--robot", "robot"), ("--torso", "torso"), ("--base", "base"))
        if getattr(args, key, None) is not None
    )
    return (
        f"{where}: run 'cleanplan reach --surface {s}{same} --tool {tool} -o reach.json "
        f"--figure reach.png' to see which part, or plan it from several base poses with "
        f"'cleanplan plan ... --bases auto'"
    )


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


def parse_base(text: str, option: str = "--base") -> tuple[float, float, float]:
    """A ``--base`` value ``x,y,yaw`` as a tuple [m, m, rad]; a :class:`UsageError` otherwise
    (also for an empty value, which is not "absent", and for NaN or Inf)."""
    try:
        vals = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise UsageError(f"{option} expects x,y,yaw in metres and radians, got {text!r}") from None
    if len(vals) != 3:
        raise UsageError(f"{option} expects three values x,y,yaw, got {text!r}")
    if not all(math.isfinite(v) for v in vals):
        raise UsageError(f"{option} expects finite numbers x,y,yaw, got {text!r}")
    refusal = yaw_refusal(vals[2])
    if refusal:
        raise UsageError(f"{option} {text}: yaw {refusal}")
    return vals  # type: ignore[return-value]


#: Most base poses ``--bases`` accepts in a list (each is a whole plan) [-].
MAX_BASES = 100


def parse_bases(text: str) -> Any:
    """A ``--bases`` value: ``"auto"`` or ``x,y,yaw;x,y,yaw;...`` as a list of tuples."""
    if text.strip() == "auto":
        return "auto"
    if not text.strip():
        raise UsageError("--bases expects 'auto' or x,y,yaw;x,y,yaw;..., got ''")
    parts = text.split(";")
    if len(parts) > MAX_BASES:
        raise UsageError(f"--bases: {len(parts)} base poses; at most {MAX_BASES}")
    return [parse_base(b, "--bases") for b in parts]


def cmd_check(args: argparse.Namespace) -> int:
    from ..check import CheckTolerances, check_plan

    tolerances = parse_set(args.set or [], CheckTolerances, "check")
    if (args.plan is None) == (args.bag is None):
        raise UsageError("give a plan JSON or --bag BAG (exactly one)")
    if args.topic is not None and args.bag is None:
        raise UsageError("--topic applies to --bag only")
    if args.bag is not None:
        from ..export import read_plan_bag

        plan = read_plan_bag(args.bag, args.topic)
    else:
        plan = Path(args.plan)
    report = check_plan(
        plan,
        tolerances,
        robot=args.robot,
        surface=None if args.surface is None else Path(args.surface),
        tool=args.tool,
        base=parse_base(args.base) if args.base else None,
    )
    if args.output:
        from extraction.io_atomic import write_text_atomic

        with writing(args, "output"):
            write_text_atomic(
                Path(args.output), json.dumps(report.to_dict(), indent=2, sort_keys=True) + "\n"
            )
    sys.stdout.write(report.table() + "\n")
    return EXIT_OK if report.passed else EXIT_INFEASIBLE
