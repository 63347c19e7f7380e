"""Fixtures shared by several test modules."""

from __future__ import annotations

import functools
import json
from importlib import resources

import pytest

from extraction import Surface, extract_pattern, load_demonstration, load_surface
from planner.pipeline import PlanOptions, plan_pattern
from planner.timing import TimingParams

#: A small reachable surface in front of the robot at its default base pose [m].
SMALL_SURFACE = Surface(size=(0.15, 0.15), origin=(0.45, -0.35, 0.65), yaw=0.0)


@functools.cache
def sample_pattern(tool: str):
    """The pattern extracted from ``tool``'s bundled sample on the training surface (once
    per session; patterns are frozen)."""
    samples = resources.files("extraction.samples")
    demo = load_demonstration(samples / f"{tool}.csv")
    return extract_pattern(demo, load_surface(samples / "training.yaml")).pattern


@pytest.fixture(scope="session")
def sponge_pattern():
    """The sponge sample's pattern."""
    return sample_pattern("sponge")


@functools.cache
def small_sponge_plan():
    """The sponge sample's plan on SMALL_SURFACE (planned once per session; a Plan is
    frozen: read it, do not change its arrays)."""
    return plan_pattern(sample_pattern("sponge"), SMALL_SURFACE, PlanOptions(tool="sponge"))


@functools.cache
def _sponge_plan_json() -> str:
    return json.dumps(small_sponge_plan().to_plan_dict())


@pytest.fixture
def real_plan() -> dict:
    """A fresh copy of the sponge sample's plan on SMALL_SURFACE (rest -> strokes -> rest),
    planned once per session."""
    return json.loads(_sponge_plan_json())


#: Work surfaces of the Panda and the UR5 near z = 0 that they plan (small, so that the
#: check and mutation tests stay fast). The Panda fails on [0.35, -0.10] (joint limits).
ROBOT_SURFACES = {
    "panda": Surface(size=(0.15, 0.15), origin=(0.30, -0.15, 0.0), yaw=0.0),
    "ur5": Surface(size=(0.15, 0.15), origin=(0.35, -0.05, 0.0), yaw=0.0),
}


@functools.cache
def robot_plan_json(robot: str, tool: str = "sponge", stroke_jerk: bool = True) -> str:
    """A real plan of ``robot`` with ``tool`` (the sponge sample's pattern, or the
    squeegee's for a uni-directional tool) on its small surface, planned once per session;
    ``stroke_jerk=False``: strokes timed without jerk limits (``timing.stroke_jerk``)."""
    surface = ROBOT_SURFACES.get(robot, SMALL_SURFACE)
    pattern = sample_pattern("squeegee" if tool == "squeegee" else "sponge")
    timing = TimingParams(stroke_jerk=stroke_jerk)
    plan = plan_pattern(pattern, surface, PlanOptions(robot=robot, tool=tool, timing=timing))
    return json.dumps(plan.to_plan_dict())


@pytest.fixture
def robot_plans() -> dict[str, dict]:
    """Fresh copies of the Panda's and the UR5's real plans (planned once per session)."""
    return {name: json.loads(robot_plan_json(name)) for name in ROBOT_SURFACES}
