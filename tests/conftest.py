"""Fixtures shared by several test modules."""

from __future__ import annotations

import functools
import json
from importlib import resources

import pytest

from extraction import Surface, extract_pattern, load_demonstration, load_surface
from planner.pipeline import PlanOptions, plan_pattern

#: A small reachable surface in front of the robot at its default base pose [m].
SMALL_SURFACE = Surface(size=(0.15, 0.15), origin=(0.45, -0.35, 0.65), yaw=0.0)


@functools.cache
def _sponge_plan_json() -> str:
    samples = resources.files("extraction.samples")
    demo = load_demonstration(samples / "sponge.csv")
    pattern = extract_pattern(demo, load_surface(samples / "training.yaml")).pattern
    plan = plan_pattern(pattern, SMALL_SURFACE, PlanOptions(tool="sponge"))
    return json.dumps(plan.to_plan_dict())


@pytest.fixture
def real_plan() -> dict:
    """A fresh copy of the sponge sample's plan on SMALL_SURFACE (rest -> strokes -> rest),
    planned once per session."""
    return json.loads(_sponge_plan_json())
