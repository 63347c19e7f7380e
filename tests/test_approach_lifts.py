"""Approach lifts the arm cannot reach are dropped (``planner.approach_lifts``): a PR2
wall of the randomized suite (case 267 of ``test_plan_robots``, seed 909) whose lift
above a stroke starting at the wall's bottom edge was out of reach, lowered or not."""

from __future__ import annotations

import numpy as np

from conftest import sample_pattern
from extraction import Surface
from planner.approach_lifts import MAX_DROPPED_LIFTS, droppable, without_lift
from planner.check import check_plan
from planner.path import SurfacePath
from planner.pipeline import PlanOptions, plan_pattern, write_plan


def _path() -> SurfacePath:
    """lift, stroke 0 (2), lift, lift, stroke 1 (2), lift."""
    contact = np.array([False, True, True, False, False, True, True, False])
    stroke = np.where(contact, [0, 0, 0, 0, 0, 1, 1, 1], -1)
    pos = np.column_stack([np.arange(8) * 0.01, np.zeros(8), np.where(contact, 0.0, 0.05)])
    quat = np.tile([0.0, 0.0, 0.0, 1.0], (8, 1))
    return SurfacePath(pos, quat, contact, stroke)


def test_only_a_lift_beside_a_stroke_in_a_run_of_lifts_is_droppable():
    path = _path()
    assert [droppable(path, k) for k in range(8)] == [
        False,  # the approach from rest: a single lift before stroke 0
        False,
        False,
        True,  # above stroke 0's end, another lift follows
        True,  # above stroke 1's start
        False,
        False,
        False,
    ]
    fewer = without_lift(path, 4)
    assert len(fewer) == 7 and fewer.contact.tolist() == [0, 1, 1, 0, 1, 1, 0]
    np.testing.assert_array_equal(fewer.position[4:], path.position[5:])
    assert not droppable(fewer, 3)  # the last lift between the strokes stays
    assert not droppable(path, 99) and MAX_DROPPED_LIFTS >= 1


PR2_WALL_EDGE = Surface(
    (0.2676516340142934, 0.20321962862382503),
    (0.6979609230262223, -0.2524503852922425, 0.7858127490591204),
    4.580560004240457,
    (-0.9913231376296222, 0.13144746783472508, 0.0),
)


def test_a_wall_whose_edge_lift_was_out_of_reach_plans_and_passes(tmp_path):
    options = PlanOptions(tool="lint_roller", robot="pr2")
    plan = plan_pattern(sample_pattern("lint_roller"), PR2_WALL_EDGE, options)
    write_plan(plan, tmp_path / "p.json")
    report = check_plan(tmp_path / "p.json")
    assert report.passed, report.failed
