"""``cleanplan demo``: the whole chain on a bundled sample demonstration.

sample demonstration -> pattern -> paths on a training-sized surface, a smaller and a
larger one -> plans for the robot (the PR2 by default) -> independent check -> figures
and a summary table, all in one output folder. The surfaces sit where the robot file's
``workspace`` says (for the PR2: the sample's own training surface). Like the CLI, this module sits at the edge: it is
the one place (with :mod:`planner.cli`) that uses extraction beyond its data types.
"""

from __future__ import annotations

import json
import shlex
import shutil
import time
from collections.abc import Callable
from importlib.resources import files
from pathlib import Path

import yaml

from extraction import Surface, extract_pattern, load_demonstration, load_surface, save_pattern
from extraction.io_atomic import write_text_atomic

from .check import check_plan
from .errors import InvalidConfig, PlanningError
from .path import save_path
from .pipeline import PlanOptions, choose_tool, plan_pattern, tiling_footprint, write_plan
from .robot import bundled_robots
from .scoring import score_poses
from .tiling import synthesize

#: Target surfaces of the demo besides the training-sized one: (size [m], corner offset
#: from the robot's ``workspace`` corner [m]). Chosen inside the PR2 right arm's
#: tool-down reach at torso 0.15 m (docs/reach.md); the Panda and UR5 reach them too.
#: Inside the PR2's soft limits its reach along x at the workspace's 0.65 m table spans
#: about 0.37-0.70 m for every sample tool (the elbow folds to -2.12 rad, not -2.32): the
#: large surface, 0.35 x 0.50 m from x = 0.34 m before, is 0.30 x 0.50 m from the corner.
DEMO_TARGETS = {
    "small": ((0.25, 0.20), (0.04, 0.10, 0.0)),
    "large": ((0.30, 0.50), (0.0, 0.0, 0.0)),
}

SAMPLE_TOOLS = ("sweeper", "squeegee", "lint_roller", "duster", "sponge", "scrubber")


def demo_surfaces(training: Surface, workspace) -> dict[str, Surface]:
    """The demo's surfaces: the training surface's size at the ``workspace`` corner
    [x, y, z] [m], and :data:`DEMO_TARGETS` beside it (all level, yaw 0)."""
    corner = tuple(float(v) for v in workspace)
    out = {"training": Surface(size=training.size, origin=corner, yaw=0.0)}
    for name, (size, offset) in DEMO_TARGETS.items():
        origin = tuple(c + o for c, o in zip(corner, offset, strict=True))
        out[name] = Surface(size=size, origin=origin, yaw=0.0)
    return out


def run_demo(
    outdir: Path,
    *,
    tool: str = "sponge",
    robot: str | Path | None = None,
    progress: Callable[[str], None] | None = None,
) -> tuple[str, int]:
    """Run the demo into ``outdir``; returns the summary table (Markdown) and how many
    of its plans could not be made or fail their check.

    Args:
        outdir: output folder (created; when the demo made it and fails, a full disk or
            Ctrl-C, it is removed again: no partial demo folder is left).
        tool: a bundled sample's tool.
        robot: a bundled robot's name or a robot YAML with a ``workspace``; ``None``: the
            PR2.

    Raises:
        InvalidConfig: unknown sample tool, or a robot file without ``workspace``.
        PlanningError / ExtractionError: a stage failed (the message names it).
    """
    created = not Path(outdir).exists()
    require_demo_folder(Path(outdir))
    try:
        return _run_demo(Path(outdir), tool, robot, progress)
    except BaseException:
        if created and Path(outdir).is_dir():
            shutil.rmtree(outdir, ignore_errors=True)
        raise


#: The first line of every demo's ``summary.md``: how an earlier demo's folder is told.
SUMMARY_TITLE = "# cleanplan demo: "
#: The file a demo writes first into its folder: an interrupted demo's folder is told by
#: it (its summary.md is written last).
DEMO_MARKER = ".cleanplan-demo"


def require_demo_folder(outdir: Path) -> None:
    """InvalidConfig (exit 2) unless ``outdir`` is new, a folder of hidden files only
    (``.gitkeep``), or an earlier demo's (:data:`DEMO_MARKER`, or a ``summary.md`` starting
    with :data:`SUMMARY_TITLE`): the demo writes its files by fixed names, and would
    replace a user's ``pattern.json`` or ``summary.md`` without a word."""
    if not outdir.is_dir():
        return
    try:
        if (
            all(p.name.startswith(".") for p in outdir.iterdir())
            or (outdir / DEMO_MARKER).is_file()
        ):
            return
        with open(outdir / "summary.md", encoding="utf-8") as fh:
            if fh.readline().startswith(SUMMARY_TITLE):
                return
    except (OSError, UnicodeDecodeError):
        pass
    raise InvalidConfig(
        "is a folder that holds other files, not an earlier demo's (its files would be "
        "replaced); give a new or empty folder",
        source=str(outdir),
    )


def _run_demo(
    outdir: Path, tool: str, robot: str | Path | None, progress: Callable[[str], None] | None
) -> tuple[str, int]:
    """:func:`run_demo`'s work."""
    say = progress or (lambda _m: None)
    if tool not in SAMPLE_TOOLS:
        raise InvalidConfig(
            f"no bundled sample for '{tool}'; choose one of {', '.join(SAMPLE_TOOLS)}", field="tool"
        )
    from .figures import (
        figure_coverage,
        figure_extraction,
        figure_overlay,
        figure_paths,
        figure_plan,
    )
    from .robot import load_robot

    rob = load_robot(robot)
    if rob.workspace is None:
        raise InvalidConfig(
            "the demo needs the robot's workspace [x, y, z]", source=rob.source, field="workspace"
        )
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    write_text_atomic(outdir / DEMO_MARKER, "written by cleanplan demo\n")
    samples = files("extraction.samples")
    demo = load_demonstration(str(samples / f"{tool}.csv"))
    training = load_surface(str(samples / "training.yaml"))
    say(f"demo: {tool} sample, {len(demo)} samples over {demo.duration:.1f} s")

    t0 = time.perf_counter()
    result = extract_pattern(demo, training)
    pattern = result.pattern
    save_pattern(pattern, outdir / "pattern.json")
    figure_extraction(result, demo, outdir / "extraction.png")
    say(
        f"extract: {pattern.tool_class}, {pattern.repetitions} strokes, "
        f"pattern {pattern.application_length * 100:.1f} cm ({time.perf_counter() - t0:.2f} s)"
    )

    tool_obj = choose_tool(pattern, tool)
    demo_score = score_poses(
        demo.position,
        demo.orientation,
        training,
        tool_obj,
        kind="demonstration",
        source=f"{tool}.csv",
    )
    figure_coverage(demo_score, outdir / "demonstration-coverage.png")

    surfaces = demo_surfaces(training, rob.workspace)
    rows = [
        (
            "demonstration",
            training,
            None,
            demo_score.coverage.fraction,
            demo_score.coverage.grid_score,
        )
    ]
    paths = []
    (outdir / "surfaces").mkdir(exist_ok=True)
    for name, surface in surfaces.items():
        write_text_atomic(
            outdir / "surfaces" / f"{name}.yaml",
            yaml.safe_dump(surface.to_dict(), default_flow_style=None, sort_keys=True),
        )
        width, depth = tiling_footprint(tool_obj)
        path = synthesize(pattern, surface, tool_width=width, tool_depth=depth)
        save_path(path, outdir / f"{name}.path.csv")
        paths.append((surface, path))
        path_score = score_poses(
            path.position, path.orientation, surface, tool_obj, contact=path.contact
        )
        if name == "training":
            figure_overlay(
                result.segmentation.points,
                result.segmentation.contact,
                path,
                surface,
                outdir / "overlay.png",
            )
            figure_coverage(path_score, outdir / "training-path-coverage.png")
        say(
            f"synthesize: {name} {surface.size[0]:.2f} x {surface.size[1]:.2f} m, {path.n_strokes} strokes, "
            f"path coverage {100 * path_score.coverage.fraction:.1f} %"
        )
    figure_paths(pattern, paths, outdir / "paths.png")

    plan_rows = []
    for name, surface in surfaces.items():
        t0 = time.perf_counter()
        try:
            plan = plan_pattern(pattern, surface, PlanOptions(tool=tool, robot=robot))
        except PlanningError as exc:
            plan_rows.append((name, surface, None, str(exc)))
            say(f"plan: {name}: {exc}")
            continue
        seconds = time.perf_counter() - t0
        write_plan(plan, outdir / f"{name}.plan.json", csv_path=outdir / f"{name}.plan.csv")
        figure_plan(plan, outdir / f"{name}.plan.png")
        report = check_plan(outdir / f"{name}.plan.json", robot=robot)
        write_text_atomic(outdir / f"{name}.check.txt", report.table() + "\n")
        write_text_atomic(
            outdir / f"{name}.check.json",
            json.dumps(report.to_dict(), indent=2, sort_keys=True) + "\n",
        )
        _write_page(outdir / f"{name}.plan.json", outdir / f"{name}.view", say)
        plan_rows.append((name, surface, (plan, report), ""))
        say(
            f"plan: {name}: {plan.trajectory.duration:.1f} s of motion, coverage {100 * plan.coverage:.1f} %, "
            f"check {'passed' if report.passed else 'FAILED'} ({seconds:.2f} s to plan)"
        )

    summary = _summary(tool, rob.name, pattern, rows, paths, plan_rows, outdir, robot_flag(robot))
    write_text_atomic(outdir / "summary.md", summary + "\n")
    failed = sum(1 for *_, res, _err in plan_rows if res is None or not res[1].passed)
    return summary, failed


def _write_page(plan: Path, out: Path, say: Callable[[str], None]) -> None:
    """The plan's 3D page (``cleanplan view PLAN --html OUT``)."""
    from .view import build_view, write_html

    t0 = time.perf_counter()
    session = build_view(plan)
    try:
        write_html(session, out, plan.name)
    finally:
        session.stop()
    say(f"view: {out / 'index.html'} ({time.perf_counter() - t0:.2f} s)")


def robot_flag(robot: str | Path | None) -> str:
    """`` --robot FILE`` for a robot file, else ``""``: the check finds a plan's robot by
    the plan's ``robot.name``, which for a robot file need not be a bundled robot's."""
    if robot is None or str(robot) in bundled_robots():
        return ""
    return f" --robot {shlex.quote(str(robot))}"


def _summary(
    tool, robot_name, pattern, rows, paths, plan_rows, outdir: Path, recheck: str = ""
) -> str:
    lines = [
        f"{SUMMARY_TITLE}{tool} on the {robot_name}",
        "",
        f"Pattern: {pattern.tool_class}, application {'+' if pattern.application_sign > 0 else '-'}"
        f"{pattern.application_axis}, repetition {'+' if pattern.repetition_sign > 0 else '-'}"
        f"{pattern.repetition_axis}, {pattern.repetitions} strokes in the demonstration, "
        f"pattern {pattern.application_length * 100:.1f} cm long.",
        f"Demonstration coverage on the training surface: {100 * rows[0][3]:.1f} % "
        f"(grid score {100 * rows[0][4]:.0f} %).",
        "",
        "| surface | size [m] | strokes | waypoints | motion [s] | coverage | check |",
        "|---|---|---|---|---|---|---|",
    ]
    for (name, surface, res, err), (_, path) in zip(plan_rows, paths, strict=True):
        size = f"{surface.size[0]:.2f} x {surface.size[1]:.2f}"
        if res is None:
            lines.append(f"| {name} | {size} | {path.n_strokes} | {len(path)} | - | - | {err} |")
            continue
        plan, report = res  # the planning time goes to the progress lines only (not a
        # file: the same inputs give the same bytes)
        lines.append(
            f"| {name} | {size} | {path.n_strokes} | {len(path)} | {plan.trajectory.duration:.1f} | "
            f"{100 * plan.coverage:.1f} % | {'passed' if report.passed else 'FAILED: ' + ', '.join(report.failed)} |"
        )
    lines += [
        "",
        f"Files in {outdir}: summary.md (this table), pattern.json, extraction.png, paths.png, "
        "overlay.png, demonstration-coverage.png, training-path-coverage.png, "
        "<surface>.path.csv, <surface>.plan.json/.csv/.png, <surface>.check.txt/.json, "
        "<surface>.view/index.html (the plan in 3D: open it in a browser), "
        f"surfaces/*.yaml. Re-check a plan with: cleanplan check <surface>.plan.json{recheck}",
    ]
    return "\n".join(lines)
