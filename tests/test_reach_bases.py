"""Base placement: candidates clear of the table, set cover, uncovered points reported.
The issue's 1.2 x 0.8 m and 2 x 1 m tables run with CLEANPLAN_SLOW=1."""

from __future__ import annotations

import os

import numpy as np
import pytest

from extraction import Surface
from planner.reach.bases import BaseParams, _cover, candidates, plan_bases, surface_in_base
from planner.reach.footprint import base_clear_of_table
from planner.tools import get_tool


def test_candidates_clear_and_facing():
    s = Surface((1.2, 0.8), (1.0, -0.4, 0.72))
    p = BaseParams()
    c = candidates(s, p)
    assert len(c) > 20
    for pose in c:
        assert base_clear_of_table(pose, s, p.clearance - 1e-6)
        centre = np.array([1.6, 0.0])
        toward = centre - pose[:2]
        assert np.dot(toward, [np.cos(pose[2]), np.sin(pose[2])]) > 0


def test_surface_in_base_round_trip():
    s = Surface((1.0, 0.5), (1.0, -0.4, 0.72), yaw=0.3)
    pose = np.array([0.2, -0.7, 1.1])
    moved = surface_in_base(s, pose)
    c, si = np.cos(pose[2]), np.sin(pose[2])
    local = np.array([[0.3, 0.2, 0.0]])
    w = s.to_world(local)[0]
    b = moved.to_world(local)[0]
    assert np.allclose([c * b[0] - si * b[1] + pose[0], si * b[0] + c * b[1] + pose[1], b[2]], w)


def test_cover_finds_minimum_and_margin_tiebreak():
    reach = np.array([[1, 1, 0, 0], [0, 0, 1, 1], [1, 1, 1, 0], [0, 1, 1, 1]], dtype=bool)
    margin = np.array([[0.1] * 4, [0.1] * 4, [0.5] * 4, [0.5] * 4])
    assert _cover(reach, margin, 1000) == [2, 3]


def test_small_table_plan():
    s = Surface((0.5, 0.4), (1.0, -0.2, 0.72))
    p = BaseParams(resolution=0.05, spacing=0.2, overhang=0.2)
    plan = plan_bases(s, get_tool("sponge"), params=p)
    assert plan.covered_fraction + len(plan.uncovered) / len(plan.points) == pytest.approx(1.0)
    assert len(plan.poses) >= plan.lower_bound >= 1
    for pose in plan.poses:
        assert base_clear_of_table(pose, s, p.clearance - 1e-6)
    assert plan.to_dict()["assignment"]


@pytest.mark.skipif(not os.environ.get("CLEANPLAN_SLOW"), reason="set CLEANPLAN_SLOW=1")
@pytest.mark.parametrize("size", [(1.2, 0.8), (2.0, 1.0)])
def test_issue_tables(size):
    s = Surface(size, (1.0, -0.4, 0.72))
    plan = plan_bases(s, get_tool("sponge"))
    print(size, len(plan.poses), plan.lower_bound, plan.covered_fraction, plan.seconds)
    assert plan.covered_fraction + len(plan.uncovered) / len(plan.points) == pytest.approx(1.0)
    if size == (1.2, 0.8):
        assert plan.covered_fraction == 1.0
