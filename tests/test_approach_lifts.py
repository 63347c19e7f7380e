"""Approach lifts the arm cannot reach are dropped (``planner.approach_lifts``): a PR2
wall of the randomized suite (case 267 of ``test_plan_robots``, seed 909, moved: see
``PR2_WALL_EDGE``) whose lift above a stroke starting at the wall's bottom edge is out of
reach, lowered or not."""

from __future__ import annotations

import numpy as np

from conftest import sample_pattern
from extraction import Surface
from planner import pipeline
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


#: Case 267's wall moved 5.5 cm back along its normal and 3.1 cm down (its origin was
#: (0.698, -0.252, 0.786)): with the URDF's soft limits held (the elbow stops at -2.1213,
#: 0.2 rad before its <limit>) the case's own wall and walls up to 5 cm back fail (a
#: self-collision or an unreachable contact waypoint), and 6 cm back every lift is in
#: reach; here the lift above a stroke starting at the bottom edge is out of reach again
#: and is dropped.
PR2_WALL_EDGE = Surface(
    (0.2676516340142934, 0.20321962862382503),
    (0.752, -0.26, 0.755),
    4.580560004240457,
    (-0.9913231376296222, 0.13144746783472508, 0.0),
)


def test_a_wall_whose_edge_lift_was_out_of_reach_plans_and_passes(tmp_path, monkeypatch):
    dropped = []

    def spy(path, k):
        dropped.append(k)
        return without_lift(path, k)

    monkeypatch.setattr(pipeline, "without_lift", spy)
    options = PlanOptions(tool="lint_roller", robot="pr2")
    plan = plan_pattern(sample_pattern("lint_roller"), PR2_WALL_EDGE, options)
    assert 1 <= len(dropped) <= MAX_DROPPED_LIFTS  # the scenario: a lift out of reach
    write_plan(plan, tmp_path / "p.json")
    report = check_plan(tmp_path / "p.json")
    assert report.passed, report.failed
