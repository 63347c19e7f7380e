"""What the check judges between a plan's samples: the quintic reconstruction a controller
interpolating them follows (planner.checks.resample.densified), for the geometry of a sparse
plan and for the position limits of any; and the exact time grid the derivative checks read."""

from __future__ import annotations

import copy
import functools
import json

import numpy as np
import pytest

from conftest import _sponge_plan_json
from planner.check import check_plan
from planner.checks.plan_file import parse_plan
from planner.checks.resample import densified
from planner.checks.tolerances import CheckTolerances


@functools.cache
def _sparse_json(rate: float) -> str:
    """The small sponge plan made by the planner at ``rate`` [Hz] (2 Hz: samples 0.5 s
    apart, which the check accepts)."""
    from conftest import SMALL_SURFACE, sample_pattern
    from planner.pipeline import PlanOptions, plan_pattern

    options = PlanOptions(tool="sponge", rate=rate)
    return json.dumps(plan_pattern(sample_pattern("sponge"), SMALL_SURFACE, options).to_plan_dict())


def _sparse(rate: float = 2.0) -> dict:
    return json.loads(_sparse_json(rate))


def _failed(plan: dict) -> list[str]:
    return check_plan(plan).failed


def test_densified_keeps_the_samples_and_fills_the_intervals():
    (data,) = parse_plan(_sparse(), None, None)
    ok = np.ones(data.time.size, bool)
    dense = densified(data, ok, 0.01)
    assert dense.time.size == 50 * (data.time.size - 1) + 1
    at = np.searchsorted(dense.time, data.time)
    np.testing.assert_array_equal(dense.positions[at], data.positions)
    np.testing.assert_array_equal(dense.contact[at], data.contact)
    # between samples: contact only where both ends are
    inner = np.setdiff1d(np.arange(dense.time.size), at)
    k = np.searchsorted(data.time, dense.time[inner]) - 1
    np.testing.assert_array_equal(dense.contact[inner], data.contact[k] & data.contact[k + 1])
    assert np.max(np.diff(dense.time)) <= 0.01 + 1e-12
    # a 100 Hz plan is judged at its samples
    (fast,) = parse_plan(json.loads(_sponge_plan_json()), None, None)
    assert densified(fast, np.ones(fast.time.size, bool), 0.01) is fast


def test_a_sparse_plan_that_plunges_between_samples_fails():
    """At 2 Hz the finite-difference allowance exceeds the limits: a velocity edit that
    sends the reconstruction several mm into the surface between two contact samples
    passed (exit 0) when contact was judged at the samples only."""
    plan = _sparse()
    assert _failed(plan) == []
    points = plan["points"]
    inside = [
        i
        for i in range(1, len(points) - 1)
        if points[i - 1]["contact"] and points[i]["contact"] and points[i + 1]["contact"]
    ]
    i = inside[len(inside) // 2]
    edited = copy.deepcopy(plan)
    v = edited["points"][i]["velocities"]
    edited["points"][i]["velocities"] = [x + 0.15 for x in v]
    report = check_plan(edited)
    assert "contact_distance" in report.failed
    item = next(it for it in report.items if it.name == "contact_distance")
    assert "on their reconstruction" in item.detail and item.sample in (i - 1, i)
    # judged at the samples only (geometry_period above the spacing), it passes
    loose = CheckTolerances(geometry_period=1.0)
    assert "contact_distance" not in check_plan(edited, loose).failed


def test_a_position_limit_crossed_between_samples_fails():
    """A joint whose samples stay inside its limit but whose reconstruction between two of
    them crosses it (a velocity left pointing out at the last sample before the limit)."""
    plan = json.loads(_sponge_plan_json())
    points = plan["points"]
    from planner.robot import load_robot

    robot = load_robot("pr2")
    j = 0
    # position_limits judges the URDF's <limit> (robot.upper is narrowed to the soft
    # limits, 0.15 rad inside: the row soft_limits judges those, at the samples only); the
    # reduced model keeps the <limit> values
    upper = float(robot.model.upperPositionLimit[robot.model.joints[j + 1].idx_q])
    n = len(points)
    i = n // 2
    # the joint held at 0.5 mrad below its limit over 3 samples, arriving with a velocity
    for k in (i - 1, i, i + 1):
        points[k]["positions"][j] = upper - 5e-4
        points[k]["velocities"][j] = 0.0
        points[k]["accelerations"][j] = 0.0
    points[i]["velocities"][j] = 0.3  # the quintic overshoots by ~0.5 mrad between i, i+1
    report = check_plan(plan)
    item = next(it for it in report.items if it.name == "position_limits")
    assert item.value > 0.0 and "on their reconstruction" in item.detail


@pytest.mark.parametrize("noise", [1e-7, 2e-7])
def test_stamps_off_the_grid_by_less_than_the_period_tolerance_pass(noise):
    """Stamps with +-0.1 or 0.2 us of noise (inside period_tolerance, 1 us) failed
    acceleration_resampled at 1.002x and 1.012x: the derivative checks now read the exact
    grid once fixed_period holds."""
    plan = json.loads(_sponge_plan_json())
    rng = np.random.default_rng(0)
    for k, point in enumerate(plan["points"][1:-1], start=1):
        point["time_from_start"] = round(k * 0.01 + rng.uniform(-noise, noise), 12)
    assert _failed(plan) == []
