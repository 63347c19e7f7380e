"""``cleanplan extract``, ``synthesize`` and ``score``: from a demonstration to a path.

extract learns the cleaning pattern from one demonstration, synthesize tiles it over a
target surface, and score simulates the cleaning of a demonstration or a path.
Heavy modules are imported inside each command, so that ``cleanplan --help`` stays fast.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from .errors import EXIT_OK, UsageError
from .files import final_path, writing
from .output import write_json_stdout
from .settings import LOAD_PREFIX, parse_load_set, parse_set

#: ``--set`` names of ``cleanplan extract`` with this prefix set the loader's checks.


def refuse_topic_on_csv(demo: str, topic: str | None) -> None:
    """``--topic`` names a bag's PoseStamped topic: with a CSV it would be ignored."""
    if topic is not None and Path(demo).suffix.lower() == ".csv":
        raise UsageError(f"--topic applies to bags only; {demo} is a CSV")


def loader_settings(pairs: list[str], command: str):
    """``LoadParams`` from ``--set load.NAME=VALUE`` pairs of a command that only reads a
    demonstration (``score``, ``view --demo``); any other pair is a UsageError."""
    other = [p for p in pairs if not p.startswith(LOAD_PREFIX)]
    if other:
        raise UsageError(
            f"{command}'s --set takes the loader's checks as load.NAME=VALUE "
            f"(docs/parameters.md), got {other[0]!r}"
        )
    return parse_load_set(pairs)


def cmd_extract(args: argparse.Namespace) -> int:
    from extraction import DemonstrationRejected, InvalidInput, load_surface, save_pattern
    from extraction.extract import ExtractionParams, extract_pattern
    from extraction.load import load_demonstration

    refuse_topic_on_csv(args.demo, args.topic)
    # --set load.NAME=VALUE: the loader's checks (LoadParams); the rest: the extraction's
    pairs = args.set or []
    load_params = parse_load_set(pairs)
    params = parse_set(
        [p for p in pairs if not p.startswith(LOAD_PREFIX)], ExtractionParams, "extraction"
    )
    demo = load_demonstration(args.demo, topic=args.topic, params=load_params)
    surface = load_surface(args.surface) if args.surface else None
    try:
        result = extract_pattern(demo, surface, params)
    except DemonstrationRejected as exc:  # the line names the demonstration, as exit 2's do
        raise DemonstrationRejected(
            exc.reason, f"{args.demo}: {exc.message}", advice=exc.advice
        ) from None
    except InvalidInput as exc:
        if exc.source is not None or surface is None or exc.field != "normal":
            raise
        raise InvalidInput(exc.message, source=args.surface, field=exc.field) from None
    if args.figure:
        from ..figures import figure_extraction

        with writing(args, "figure"):
            figure_extraction(result, demo, args.figure)
    with writing(args, "output"):
        save_pattern(result.pattern, args.output)
    p = result.pattern
    write_json_stdout(
        {
            "pattern": final_path(args, "output"),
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


def cmd_synthesize(args: argparse.Namespace) -> int:
    from extraction import load_pattern, load_surface

    from ..path import save_path
    from ..tiling import TilingParams, synthesize
    from ..tools import choose_tool, tiling_footprint

    pattern = load_pattern(args.pattern)
    target = load_surface(args.surface)
    # NAME=VALUE, or tiling.NAME=VALUE as in plan's --set (and in the errors' field names)
    pairs = [p.removeprefix("tiling.") for p in args.set or []]
    params = parse_set(pairs, TilingParams, "tiling")
    # the tool and footprint plan tiles with, so that the path scored is the path planned
    tool = choose_tool(pattern, args.tool)
    width, depth = tiling_footprint(tool)
    path = synthesize(pattern, target, params, tool_width=width, tool_depth=depth)
    if args.figure:
        from ..figures import figure_paths

        with writing(args, "figure"):
            figure_paths(pattern, [(target, path)], args.figure)
    with writing(args, "output"):
        save_path(path, args.output)
    write_json_stdout(
        {
            "path": final_path(args, "output"),
            "waypoints": len(path),
            "strokes": path.n_strokes,
            "contact_waypoints": int(path.contact.sum()),
        }
    )
    return EXIT_OK


def cmd_score(args: argparse.Namespace) -> int:
    from extraction import load_surface

    from ..scoring import score_poses
    from ..tools import get_tool

    refuse_topic_on_csv(args.input, args.topic)  # a demonstration CSV or a path CSV
    load_params = loader_settings(args.set or [], "score")
    surface = load_surface(args.surface)
    tool = get_tool(args.tool)
    if _is_path_csv(args.input):
        if args.set:
            raise UsageError(
                f"--set load.NAME=VALUE reads a demonstration; {args.input} is a path CSV"
            )
        from ..path import load_path

        path = load_path(args.input)
        result = score_poses(
            path.position,
            path.orientation,
            surface,
            tool,
            contact=path.contact,
            kind="path",
            source=str(args.input),
            on_plane=True,
        )
    else:
        from extraction.load import load_demonstration

        demo = load_demonstration(args.input, topic=args.topic, params=load_params)
        result = score_poses(
            demo.position,
            demo.orientation,
            surface,
            tool,
            kind="demonstration",
            source=str(args.input),
        )
    if args.figure:
        from ..figures import figure_coverage

        with writing(args, "figure"):
            figure_coverage(result, args.figure)
    summary = result.summary()
    if args.output:
        from extraction.io_atomic import write_text_atomic

        with writing(args, "output"):
            write_text_atomic(
                Path(args.output), json.dumps(summary, indent=2, sort_keys=True) + "\n"
            )
    write_json_stdout({k: v for k, v in summary.items() if k != "grid"})
    return EXIT_OK


def _is_path_csv(file: str) -> bool:
    """True when ``file`` is a path CSV (its header starts with x,y,z and has contact,stroke)."""
    from ..path import PATH_COLUMNS

    p = Path(file)
    if p.suffix.lower() != ".csv" or not p.is_file():
        return False
    with p.open("r", errors="replace") as fh:
        header = fh.readline().strip()
    return tuple(h.strip() for h in header.split(",")) == PATH_COLUMNS
