"""The ``cleanplan`` command line: a thin layer over the library.

Every command is a function of the library that a user can call from Python too;
this module only parses arguments, maps exceptions to exit codes and prints.
Results go to stdout; messages, progress and warnings go to stderr.

Exit codes (``docs/formats.md``): 0 done, 1 internal error, 2 usage or malformed
input, 3 demonstration rejected, 4 infeasible, 5 some batch jobs failed.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import traceback
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

EXIT_OK = 0
EXIT_INTERNAL = 1
EXIT_USAGE = 2
EXIT_REJECTED = 3
EXIT_INFEASIBLE = 4
EXIT_BATCH_FAILED = 5


class UsageError(Exception):
    """A command-line usage error (exit 2)."""

    exit_code = EXIT_USAGE


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line and exit 2 (argparse's own code)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(EXIT_USAGE, f"cleanplan {self.prog.split()[-1]}: error: {message}\n")


def _eprint(*args: Any) -> None:
    print(*args, file=sys.stderr)


def _parse_set(pairs: Sequence[str], params_type: type, what: str) -> Any:
    """Build a frozen params dataclass from ``NAME=VALUE`` strings, validating each name."""
    fields = {f.name: f for f in dataclasses.fields(params_type)}
    kwargs: dict[str, Any] = {}
    for pair in pairs:
        if "=" not in pair:
            raise UsageError(f"--set expects NAME=VALUE, got {pair!r}")
        name, raw = pair.split("=", 1)
        name = name.strip().replace("-", "_")
        if name not in fields:
            raise UsageError(
                f"unknown {what} parameter {name!r}; known: {', '.join(sorted(fields))}"
            )
        default = getattr(params_type(), name)
        try:
            if default is None:  # an optional number (e.g. a margin that defaults to the robot's)
                value: Any = float(raw)
            elif isinstance(default, bool):
                if raw.lower() not in ("true", "false", "1", "0", "yes", "no"):
                    raise ValueError(raw)
                value = raw.lower() in ("true", "1", "yes")
            elif isinstance(default, int):
                value = int(raw)
            elif isinstance(default, float):
                value = float(raw)
            else:
                value = raw
        except ValueError:
            raise UsageError(f"{what} parameter {name}: cannot parse {raw!r}") from None
        kwargs[name] = value
    return params_type(**kwargs)


def _write_json_stdout(data: Any) -> None:
    sys.stdout.write(json.dumps(data, indent=2, sort_keys=True) + "\n")


# --------------------------------------------------------------------------- extract
def cmd_extract(args: argparse.Namespace) -> int:
    from extraction import load_surface, save_pattern
    from extraction.extract import ExtractionParams, extract_pattern
    from extraction.load import load_demonstration

    demo = load_demonstration(args.demo, topic=args.topic)
    surface = load_surface(args.surface) if args.surface else None
    params = _parse_set(args.set or [], ExtractionParams, "extraction")
    result = extract_pattern(demo, surface, params)
    if args.figure:
        from .figures import figure_extraction

        figure_extraction(result, demo, args.figure)
    save_pattern(result.pattern, args.output)
    p = result.pattern
    _write_json_stdout(
        {
            "pattern": str(args.output),
            "tool_class": p.tool_class,
            "application": f"{'+' if p.application_sign > 0 else '-'}{p.application_axis}",
            "repetition": f"{'+' if p.repetition_sign > 0 else '-'}{p.repetition_axis}",
            "repetitions": p.repetitions,
            "repetition_spacing": round(p.repetition_spacing, 4),
            "pattern_length": round(p.application_length, 4),
            "surface_estimated": surface is None,
        }
    )
    return EXIT_OK


# ------------------------------------------------------------------------ synthesize
def cmd_synthesize(args: argparse.Namespace) -> int:
    from extraction import load_pattern, load_surface

    from .path import save_path
    from .tiling import TilingParams, synthesize
    from .tools import get_tool

    pattern = load_pattern(args.pattern)
    target = load_surface(args.surface)
    params = _parse_set(args.set or [], TilingParams, "tiling")
    tool = get_tool(args.tool) if args.tool else None
    path = synthesize(
        pattern,
        target,
        params,
        tool_width=tool.width if tool else None,
        tool_depth=tool.depth if tool else None,
    )
    if args.figure:
        from .figures import figure_paths

        figure_paths(pattern, [(target, path)], args.figure)
    save_path(path, args.output)
    _write_json_stdout(
        {
            "path": str(args.output),
            "waypoints": len(path),
            "strokes": path.n_strokes,
            "contact_waypoints": int(path.contact.sum()),
        }
    )
    return EXIT_OK


# ----------------------------------------------------------------------------- score
def cmd_score(args: argparse.Namespace) -> int:
    from extraction import load_surface

    from .scoring import score_poses
    from .tools import get_tool

    surface = load_surface(args.surface)
    tool = get_tool(args.tool)
    if _is_path_csv(args.input):
        from .path import load_path

        path = load_path(args.input)
        result = score_poses(
            path.position,
            path.orientation,
            surface,
            tool,
            contact=path.contact,
            kind="path",
            source=str(args.input),
        )
    else:
        from extraction.load import load_demonstration

        demo = load_demonstration(args.input, topic=args.topic)
        result = score_poses(
            demo.position,
            demo.orientation,
            surface,
            tool,
            kind="demonstration",
            source=str(args.input),
        )
    if args.figure:
        from .figures import figure_coverage

        figure_coverage(result, args.figure)
    summary = result.summary()
    if args.output:
        from extraction.io_atomic import write_text_atomic

        write_text_atomic(Path(args.output), json.dumps(summary, indent=2, sort_keys=True) + "\n")
    _write_json_stdout({k: v for k, v in summary.items() if k != "grid"})
    return EXIT_OK


def _is_path_csv(file: str) -> bool:
    """True when ``file`` is a path CSV (its header starts with x,y,z and has contact,stroke)."""
    from .path import PATH_COLUMNS

    p = Path(file)
    if p.suffix.lower() != ".csv" or not p.is_file():
        return False
    with p.open("r", errors="replace") as fh:
        header = fh.readline().strip()
    return tuple(h.strip() for h in header.split(",")) == PATH_COLUMNS


# ------------------------------------------------------------------------------ plan
def cmd_plan(args: argparse.Namespace) -> int:
    from extraction import load_pattern, load_surface

    from .pipeline import PlanOptions, plan_pattern, write_plan

    groups = _plan_set(args.set or [])
    if args.smooth and "smoothing" not in groups:
        from .ik.smoothing import SmoothingParams

        groups["smoothing"] = SmoothingParams()
    pattern = load_pattern(args.pattern)
    surface = load_surface(args.surface)
    options = PlanOptions(
        robot=args.robot,
        tool=args.tool,
        torso=args.torso,
        rate=args.rate,
        base_pose=_parse_base(args.base) if args.base else None,
        **groups,
    )
    progress = _eprint if args.verbose else None
    if args.bases:
        return _plan_multi(args, pattern, surface, options, progress)
    plan = plan_pattern(pattern, surface, options, progress=progress)
    if args.figure:
        from .figures import figure_plan

        figure_plan(plan, args.figure)
    write_plan(plan, args.output, csv_path=args.csv)
    _write_json_stdout({"plan": str(args.output), **plan.summary()})
    return EXIT_OK


def _plan_set(pairs: Sequence[str]) -> dict[str, Any]:
    """``--set GROUP.NAME=VALUE`` of ``cleanplan plan``: {group: params} for PlanOptions
    (a ``smoothing.`` setting turns the smoothing NLP on)."""
    from .ik import IKParams
    from .ik.smoothing import SmoothingParams
    from .tiling import TilingParams
    from .timing import TimingParams

    types = {
        "tiling": TilingParams,
        "ik": IKParams,
        "timing": TimingParams,
        "smoothing": SmoothingParams,
    }
    by_group: dict[str, list[str]] = {}
    for pair in pairs:
        group, dot, rest = pair.partition(".")
        if not dot or group not in types:
            raise UsageError(
                f"--set expects GROUP.NAME=VALUE with GROUP one of {', '.join(types)}, got {pair!r}"
            )
        by_group.setdefault(group, []).append(rest)
    return {g: _parse_set(v, types[g], g) for g, v in by_group.items()}


def _plan_multi(
    args: argparse.Namespace, pattern: Any, surface: Any, options: Any, progress: Any
) -> int:
    """``cleanplan plan --bases``: one trajectory per base pose, as a multi-segment plan."""
    from .reach.multi import plan_multi, write_multi_plan

    if args.base or args.csv:
        raise UsageError("--bases plans from several base poses: it takes neither --base nor --csv")
    bases: Any = "auto" if args.bases == "auto" else [_parse_base(b) for b in args.bases.split(";")]
    multi = plan_multi(pattern, surface, options, bases=bases, progress=progress)
    if args.figure:
        from .reach.figure import figure_multi

        figure_multi(multi, args.figure)
    write_multi_plan(multi, args.output)
    _write_json_stdout({"plan": str(args.output), **multi.summary()})
    return EXIT_OK


def _parse_base(text: str) -> tuple[float, float, float]:
    try:
        vals = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise UsageError(f"--base expects x,y,yaw in metres and radians, got {text!r}") from None
    if len(vals) != 3:
        raise UsageError(f"--base expects three values x,y,yaw, got {text!r}")
    return vals  # type: ignore[return-value]


# ----------------------------------------------------------------------------- check
def cmd_check(args: argparse.Namespace) -> int:
    from .check import CheckTolerances, check_plan

    tolerances = _parse_set(args.set or [], CheckTolerances, "check")
    report = check_plan(Path(args.plan), tolerances)
    if args.output:
        from extraction.io_atomic import write_text_atomic

        write_text_atomic(
            Path(args.output), json.dumps(report.to_dict(), indent=2, sort_keys=True) + "\n"
        )
    sys.stdout.write(report.table() + "\n")
    return EXIT_OK if report.passed else EXIT_INFEASIBLE


# ----------------------------------------------------------------------------- batch
def cmd_batch(args: argparse.Namespace) -> int:
    from .batch import run_cli

    return run_cli(
        args.jobs,
        args.output,
        workers=args.workers,
        scheduler=args.scheduler,
        retry_failed=args.retry_failed,
    )


# ----------------------------------------------------------------------------- reach
def cmd_reach(args: argparse.Namespace) -> int:
    from extraction.io_atomic import write_text_atomic

    from .reach import run_reach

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
        from .reach.figure import figure_reach

        figure_reach(result, args.figure)
    write_text_atomic(
        Path(args.output), json.dumps(result.to_dict(), indent=1, sort_keys=True) + "\n"
    )
    _write_json_stdout({"reach": str(args.output), **result.summary()})
    return EXIT_OK


# ------------------------------------------------------------------------------ demo
def cmd_demo(args: argparse.Namespace) -> int:
    from .demo import run_demo

    summary = run_demo(Path(args.output), tool=args.tool, progress=_eprint)
    sys.stdout.write(summary + "\n")
    return EXIT_OK


# ---------------------------------------------------------------------------- parser
_EXAMPLES = {
    "extract": "example:\n  cleanplan extract demo.csv --surface training.yaml -o sponge.pattern.json --figure extract.png",
    "synthesize": "example:\n  cleanplan synthesize sponge.pattern.json --surface table.yaml -o table.path.csv --figure path.png",
    "score": "example:\n  cleanplan score demo.csv --surface training.yaml --tool sponge -o score.json --figure coverage.png",
    "plan": "example:\n  cleanplan plan sponge.pattern.json --surface table.yaml --tool sponge -o plan.json --csv plan.csv --figure plan.png",
    "check": "example:\n  cleanplan check plan.json",
    "reach": "example:\n  cleanplan reach --surface table.yaml --tool sponge --resolution 0.02 -o reach.json --figure reach.png\n"
    "  cleanplan reach --surface big-table.yaml --plan-bases -o bases.json --figure bases.png",
    "batch": "example:\n  cleanplan batch jobs.yaml -o results\n"
    "  cleanplan batch jobs.yaml -o results --scheduler tcp://scheduler-host:8786",
    "demo": "example:\n  cleanplan demo -o cleanplan-demo",
}


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every ``cleanplan`` command."""
    parser = _Parser(
        prog="cleanplan",
        description="Learn a surface-cleaning action from one demonstration and plan it on other surfaces.",
        epilog="Run 'cleanplan COMMAND --help' for a command's options and an example.",
    )
    parser.add_argument(
        "--debug", action="store_true", help="show the traceback of internal errors"
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    def add(
        name: str, func: Callable[[argparse.Namespace], int], help_: str
    ) -> argparse.ArgumentParser:
        p = sub.add_parser(
            name,
            help=help_,
            description=help_,
            epilog=_EXAMPLES[name],
            formatter_class=argparse.RawDescriptionHelpFormatter,
        )
        p.set_defaults(func=func)
        p.add_argument("--debug", action="store_true", help="show the traceback of internal errors")
        return p

    p = add(
        "extract",
        cmd_extract,
        "Extract the cleaning pattern from one demonstration (CSV or ROS bag).",
    )
    p.add_argument(
        "demo", help="demonstration: CSV (t,x,y,z,qx,qy,qz,qw), ROS 1 .bag or ROS 2 bag folder"
    )
    p.add_argument(
        "--surface", help="training surface YAML; estimated from the contact samples when absent"
    )
    p.add_argument("--topic", help="geometry_msgs/PoseStamped topic of a bag")
    p.add_argument("-o", "--output", required=True, help="pattern JSON to write")
    p.add_argument("--figure", help="PNG: segmentation (paper Fig. 4) and pattern (Fig. 5)")
    p.add_argument(
        "--set",
        action="append",
        metavar="NAME=VALUE",
        help="override an extraction threshold (see docs/parameters.md); repeatable",
    )

    p = add(
        "synthesize",
        cmd_synthesize,
        "Tile a cleaning pattern over a target surface (paper Sec. III-F).",
    )
    p.add_argument("pattern", help="pattern JSON from 'cleanplan extract'")
    p.add_argument("--surface", required=True, help="target surface YAML")
    p.add_argument(
        "--tool", help="tool name from robots/tools.yaml (its width sets the stroke spacing)"
    )
    p.add_argument("-o", "--output", required=True, help="path CSV to write")
    p.add_argument("--figure", help="PNG: the path on the target surface")
    p.add_argument(
        "--set",
        action="append",
        metavar="NAME=VALUE",
        help="override a tiling parameter; repeatable",
    )

    p = add(
        "score",
        cmd_score,
        "Simulated cleaning score of a demonstration or a path (paper Sec. IV-D).",
    )
    p.add_argument("input", help="demonstration (CSV / bag) or path CSV")
    p.add_argument("--surface", required=True, help="surface YAML to score on")
    p.add_argument("--tool", required=True, help="tool name from robots/tools.yaml")
    p.add_argument("--topic", help="PoseStamped topic when the input is a bag")
    p.add_argument("-o", "--output", help="JSON file for the score")
    p.add_argument("--figure", help="PNG: coverage map with the 10 x 10 grid")

    p = add(
        "plan",
        cmd_plan,
        "Plan an executable PR2 joint trajectory that cleans a surface with a pattern.",
    )
    p.add_argument("pattern", help="pattern JSON from 'cleanplan extract'")
    p.add_argument("--surface", required=True, help="target surface YAML")
    p.add_argument("--robot", help="robot YAML (default: the bundled robots/pr2.yaml)")
    p.add_argument(
        "--tool",
        default=None,
        help="tool name (default: sponge or sweeper, by the pattern's class)",
    )
    p.add_argument("--torso", type=float, help="torso lift height [m] (default: the robot file's)")
    p.add_argument("--base", help="base pose x,y,yaw [m, m, rad] (default: the robot file's)")
    p.add_argument(
        "--bases",
        help="plan from several base poses: 'auto' (chosen to cover the surface) or "
        "'x,y,yaw;x,y,yaw;...'; writes a multi-segment plan",
    )
    p.add_argument(
        "--rate", type=float, default=100.0, help="sample rate of the output [Hz] (default 100)"
    )
    p.add_argument("-o", "--output", required=True, help="plan JSON to write")
    p.add_argument("--csv", help="also write the plan as CSV")
    p.add_argument("--figure", help="PNG: joints against limits and the executed contact path")
    p.add_argument("-v", "--verbose", action="store_true", help="print stage timings to stderr")
    p.add_argument(
        "--set",
        action="append",
        metavar="GROUP.NAME=VALUE",
        help="override a tiling., ik., timing. or smoothing. parameter (docs/parameters.md), "
        "e.g. timing.stroke_jerk=true; repeatable",
    )
    p.add_argument(
        "--smooth",
        action="store_true",
        help="smooth each stroke's joint path with a CasADi NLP before timing "
        "(shorter strokes on looping patterns, ~0.2 s of planning per stroke)",
    )

    p = add(
        "check",
        cmd_check,
        "Independently verify a plan: FK replay, limits at 1 kHz, finite differences.",
    )
    p.add_argument("plan", help="plan JSON from 'cleanplan plan'")
    p.add_argument("-o", "--output", help="JSON file for the check report")
    p.add_argument(
        "--set", action="append", metavar="NAME=VALUE", help="override a tolerance; repeatable"
    )

    p = add(
        "batch",
        cmd_batch,
        "Plan every job of a jobs file: in parallel, resumable, one folder per job.",
    )
    p.add_argument("jobs", help="jobs YAML (see docs/formats.md)")
    p.add_argument(
        "-o", "--output", required=True, help="output folder: <id>/ per job, summary.csv"
    )
    p.add_argument(
        "--workers", type=int, help="local worker processes (default: the number of cores)"
    )
    p.add_argument(
        "--scheduler", help="run on a Dask cluster at tcp://HOST:PORT (needs cleanplan[dask])"
    )
    p.add_argument(
        "--retry-failed",
        action="store_true",
        help="rerun the jobs that failed in an earlier run with the same inputs",
    )

    p = add(
        "reach",
        cmd_reach,
        "Map what the robot reaches on a surface; optionally choose base poses that cover it.",
    )
    p.add_argument("--surface", required=True, help="surface YAML")
    p.add_argument("--robot", help="robot YAML (default: the bundled robots/pr2.yaml)")
    p.add_argument("--tool", default="sponge", help="tool name (default sponge)")
    p.add_argument("--resolution", type=float, default=0.02, help="grid spacing [m] (default 0.02)")
    p.add_argument("--base", help="base pose x,y,yaw [m, m, rad] (default: the robot file's)")
    p.add_argument("--torso", help="torso height [m], or 'auto' for the one reaching most")
    p.add_argument(
        "--plan-bases", action="store_true", help="choose base poses that cover the surface"
    )
    p.add_argument("-o", "--output", required=True, help="reach JSON to write")
    p.add_argument("--figure", help="PNG: heat map with the robot's footprint")

    p = add("demo", cmd_demo, "Run the whole chain on the bundled sample demonstration.")
    p.add_argument(
        "-o", "--output", default="cleanplan-demo", help="output folder (default ./cleanplan-demo)"
    )
    p.add_argument("--tool", default="sponge", help="which bundled sample to use (default sponge)")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``cleanplan`` console script; returns the exit code."""
    from extraction.errors import ExtractionError

    from .errors import PlanningError

    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "command", None):
        parser.print_help(sys.stderr)
        return EXIT_USAGE
    try:
        return int(args.func(args))
    except (ExtractionError, PlanningError, UsageError) as exc:
        _eprint(f"cleanplan {args.command}: {_one_line(exc)}")
        if args.debug:
            traceback.print_exc()
        return int(getattr(exc, "exit_code", EXIT_INTERNAL))
    except KeyboardInterrupt:
        _eprint(f"cleanplan {args.command}: interrupted")
        return 130
    except Exception as exc:  # a bug: one line, the traceback with --debug
        _eprint(
            f"cleanplan {args.command}: internal error: {type(exc).__name__}: {_one_line(exc)}"
            + ("" if args.debug else " (run with --debug for the traceback)")
        )
        if args.debug:
            traceback.print_exc()
        return EXIT_INTERNAL


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
