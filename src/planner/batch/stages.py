"""The stages one batch job runs, as replaceable functions.

:class:`Stages` bundles them so that a batch can run with other implementations (the
tests use fast ones); every field must be a module-level function, so that it pickles
to worker processes and Dask workers by reference.

* ``extract(job) -> CleaningPattern``: the pattern of ``job.demo``;
* ``synthesize(pattern, surface, tool, settings) -> SurfacePath``: the surface path
  (tiling; ``settings`` the job's ``set``);
* ``plan(pattern, surface, request, plan_path, figure_path) -> dict``: plan, write
  ``plan_path`` (and the figure when ``figure_path`` is not ``None``), return the
  plan's summary (at least ``duration`` [s], ``coverage`` [-], ``waypoints``);
* ``check(plan_path) -> (passed, report)``: independently verify the written plan.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from extraction import CleaningPattern, Surface

from ..path import SurfacePath
from .jobs import Job

__all__ = [
    "DEFAULT_STAGES",
    "PlanRequest",
    "Stages",
    "check_stage",
    "extract_stage",
    "plan_stage",
    "synthesize_stage",
    "warm_up",
]


@dataclass(frozen=True)
class PlanRequest:
    """What the planning stage needs besides the pattern and the surface.

    Attributes:
        robot: robot YAML path, or ``None`` for the bundled PR2.
        tool: tool name.
        torso: torso height [m], or ``None`` (the robot file's).
        rate: sample rate [Hz].
        base_pose: ``(x, y, yaw)`` [m, m, rad], or ``None`` (the robot file's).
        settings: ``GROUP.NAME=VALUE`` overrides of the plan's parameters (a job's
            ``set``, as ``cleanplan plan --set``).
    """

    robot: str | None
    tool: str
    torso: float | None
    rate: float
    base_pose: tuple[float, float, float] | None
    settings: tuple[str, ...] = ()


def extract_stage(job: Job) -> CleaningPattern:
    """Load ``job.demo`` (and its training surface) and extract the pattern."""
    from extraction import load_demonstration, load_surface
    from extraction.extract import extract_pattern

    from .fields import load_params

    demo = load_demonstration(job.demo, topic=job.topic, params=load_params(job.settings))  # type: ignore[arg-type]
    training = None if job.training_surface is None else load_surface(job.training_surface)
    return extract_pattern(demo, training).pattern


def synthesize_stage(
    pattern: CleaningPattern, surface: Surface, tool: str, settings: tuple[str, ...] = ()
) -> SurfacePath:
    """Tile ``pattern`` over ``surface`` for ``tool`` as :func:`planner.pipeline.plan_pattern`
    does (the footprint of :func:`planner.tools.tiling_footprint`, the job's ``tiling.``
    settings), so that the job's ``<stem>.path.csv`` is the path its plan tracks."""
    from ..cli.settings import parse_plan_set
    from ..tiling import TilingParams, synthesize
    from ..tools import tiling_footprint

    width, depth = tiling_footprint(_tool(tool))
    from .fields import plan_pairs

    tiling = parse_plan_set(plan_pairs(settings)).get("tiling", TilingParams())
    return synthesize(pattern, surface, tiling, tool_width=width, tool_depth=depth)


def plan_stage(
    pattern: CleaningPattern,
    surface: Surface,
    request: PlanRequest,
    plan_path: Path,
    figure_path: Path | None,
) -> dict[str, Any]:
    """Plan with :mod:`planner.pipeline`, write the plan JSON, return ``plan.summary()``."""
    from ..cli.settings import parse_plan_set
    from ..pipeline import PlanOptions, plan_pattern, write_plan
    from .fields import plan_pairs

    options = PlanOptions(
        robot=request.robot,
        tool=request.tool,
        torso=request.torso,
        rate=request.rate,
        base_pose=request.base_pose,
        **parse_plan_set(plan_pairs(request.settings)),  # checked when the jobs file was read
    )
    plan = plan_pattern(pattern, surface, options)
    write_plan(plan, plan_path)
    if figure_path is not None:
        from ..figures import figure_plan

        figure_plan(plan, figure_path)
    return dict(plan.summary())


def check_stage(plan_path: Path, robot: str | None = None) -> tuple[bool, dict[str, Any]]:
    """Verify the written plan with :func:`planner.check.check_plan` against the job's
    robot (a bundled name or a robot YAML; ``None``: the bundled robot the plan names)."""
    from ..check import check_plan

    report = check_plan(plan_path, robot=robot)
    return bool(report.passed), report.to_dict()


@dataclass(frozen=True)
class Stages:
    """The functions a job runs (see the module docstring for their contracts)."""

    extract: Callable[[Job], CleaningPattern] = extract_stage
    synthesize: Callable[..., SurfacePath] = synthesize_stage
    plan: Callable[..., dict[str, Any]] = plan_stage
    check: Callable[..., tuple[bool, dict[str, Any]]] = check_stage


#: The real stages.
DEFAULT_STAGES = Stages()


def default_tool(pattern: CleaningPattern) -> str:
    """The tool ``cleanplan plan`` uses for ``pattern`` when none is named."""
    from ..pipeline import DEFAULT_TOOL

    return DEFAULT_TOOL[pattern.tool_class]


@functools.lru_cache(maxsize=16)
def _tool(name: str) -> Any:
    """The bundled tool ``name``, read once per worker process."""
    from ..tools import get_tool

    return get_tool(name)


@functools.lru_cache(maxsize=8)
def _robot(path: str | None) -> Any:
    from ..robot import load_robot

    return load_robot(path)


def warm_up(robots: tuple[str | None, ...]) -> None:
    """Load each robot model once in this process (a worker's initializer).

    Uses ``planner.pipeline.warm_up(robot)`` when the pipeline provides it, else a
    process-wide cache of :func:`planner.robot.load_robot`. Errors are left to the jobs:
    a robot that cannot be loaded fails the jobs that use it, with their own message.
    """
    try:
        from ..pipeline import warm_up as pipeline_warm_up
    except ImportError:
        pipeline_warm_up = _robot
    for robot in robots:
        try:
            pipeline_warm_up(robot)
        except Exception:  # noqa: BLE001, S110 - reported by the job that needs the robot
            pass
