"""Base placement: candidates clear of the table, set cover, uncovered points reported.
The issue's 1.2 x 0.8 m and 2 x 1 m tables run with CLEANPLAN_SLOW=1."""

from __future__ import annotations

import os

import numpy as np
import pytest

from extraction import Surface
from planner.reach.basemap import base_frame_map
from planner.reach.bases import BaseParams, candidates, plan_bases, surface_in_base
from planner.reach.cover import CoverParams, cover, exact_cover, greedy_cover
from planner.reach.footprint import base_clear_of_table
from planner.reach.grid import ReachParams, reach_map
from planner.robot import load_robot
from planner.tools import get_tool

#: The PR2 base footprint [m] (robots/pr2.yaml).
PR2_FOOTPRINT = load_robot(None).footprint


def test_candidates_clear_and_facing():
    s = Surface((1.2, 0.8), (1.0, -0.4, 0.72))
    p = BaseParams()
    c = candidates(s, p, PR2_FOOTPRINT)
    assert len(c) > 20
    for pose in c:
        assert base_clear_of_table(pose, PR2_FOOTPRINT, s, p.clearance - 1e-6)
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
    assert cover(reach, margin) == [2, 3]


def test_exact_cover_beats_greedy():
    # greedy takes the big middle set first and then needs two more; two suffice
    reach = np.zeros((3, 12), bool)
    reach[0, :6] = True
    reach[1, 6:] = True
    reach[2, 2:10] = True
    reach[2, :1] = True
    margin = reach * 0.1
    assert len(greedy_cover(reach, margin)) == 3
    assert cover(reach, margin) == [0, 1]
    masks = [sum(1 << k for k in np.flatnonzero(r)) for r in reach]
    found, complete = exact_cover(masks, (1 << 12) - 1, 1, 1000, 10)
    assert found == [] and complete
    # the node limit stops the search (and greedy is kept)
    assert cover(reach, margin, CoverParams(node_limit=1)) == [0, 1, 2]


def test_base_frame_lookup_agrees_with_full_maps():
    """Cached lookup (4-corner) vs the candidate's own map: the lookup must not claim
    points the full map misses, except a thin band (< 3 % of the points)."""
    s = Surface((0.6, 0.5), (1.0, -0.3, 0.72))
    rob = load_robot(None, base_pose=[0.0, 0.0, 0.0])
    tool = get_tool("sponge")
    rp = ReachParams(resolution=0.04)
    cache = base_frame_map(rob, tool, 0.72, 0.03, ReachParams(resolution=0.02))
    for pose in ([0.635, -0.1, 0.0], [0.635, 0.0, 0.3]):
        full = reach_map(rob, tool, surface_in_base(s, np.array(pose)), rp)
        world = s.to_world(np.column_stack([full.points, np.zeros(len(full.points))]))
        ok, marg = cache.lookup(world[:, :2], np.array(pose))
        assert ok.sum() > 20
        assert np.mean(ok & ~full.reachable) < 0.03
        assert np.all(marg[ok] >= 0.02 - 1e-9)


def test_small_table_plan():
    s = Surface((0.5, 0.4), (1.0, -0.2, 0.72))
    p = BaseParams(resolution=0.05, spacing=0.2, overhang=0.2)
    plan = plan_bases(s, get_tool("sponge"), params=p)
    assert plan.covered_fraction + len(plan.uncovered) / len(plan.points) == pytest.approx(1.0)
    assert len(plan.poses) >= plan.lower_bound >= 1
    for pose in plan.poses:
        assert base_clear_of_table(pose, PR2_FOOTPRINT, s, p.clearance - 1e-6)
    assert plan.to_dict()["assignment"]


@pytest.mark.skipif(not os.environ.get("CLEANPLAN_SLOW"), reason="set CLEANPLAN_SLOW=1")
@pytest.mark.parametrize("size", [(1.2, 0.8), (2.0, 1.0)])
def test_issue_tables(size):
    s = Surface(size, (1.0, -0.4, 0.72))
    plan = plan_bases(s, get_tool("sponge"))
    print(size, len(plan.poses), plan.lower_bound, plan.covered_fraction, plan.seconds)
    assert plan.covered_fraction + len(plan.uncovered) / len(plan.points) == pytest.approx(1.0)
    assert plan.seconds < 10.0
    assert plan.verified >= len(plan.poses)
    if size == (1.2, 0.8):
        assert plan.covered_fraction >= 0.99 and len(plan.poses) <= 6


@pytest.mark.parametrize(
    ("poses", "words"),
    [
        (0, "no base pose reaches any of the surface's 4 points"),
        (1, "the 1 base poses leave 3 of 4 points unreached"),
    ],
)
def test_reach_plan_bases_says_what_is_left_unreached(tmp_path, capsys, monkeypatch, poses, words):
    """A UR5 on the large table: no base pose reaches it (before: exit 0, 'bases: 0', and
    nothing said)."""
    from types import SimpleNamespace

    import planner.reach
    from planner.cli import main

    bases = SimpleNamespace(
        poses=np.zeros((poses, 3)),
        points=np.zeros((4, 2)),
        uncovered=np.zeros((4 - poses, 2)),
    )
    fake = SimpleNamespace(
        bases=bases,
        to_dict=lambda: {"format": "fake"},
        summary=lambda: {"bases": poses},
    )
    monkeypatch.setattr(planner.reach, "run_reach", lambda *a, **k: fake)
    surface = tmp_path / "s.yaml"
    surface.write_text("size: [0.2, 0.2]\norigin: [0.4, -0.3, 0.7]\n")
    out = tmp_path / "r.json"
    code = main(["reach", "--surface", str(surface), "--plan-bases", "-o", str(out)])
    assert code == 0 and out.exists()
    err = capsys.readouterr().err
    assert f"cleanplan reach: {words}" in err
    # said before the silent minute of a large surface's base planning
    assert err.startswith("cleanplan reach: then choosing base poses (a reach map per ")


def test_plan_bases_with_the_maps_base_on_the_table_says_to_give_the_map_a_base(tmp_path, capsys):
    """reach --plan-bases refused a surface over the default base, which plan --bases auto
    plans, with "move the base or the surface" only (found by a review)."""
    from planner.cli import main

    surface = tmp_path / "under.yaml"
    surface.write_text("size: [0.3, 0.3]\norigin: [-0.15, -0.15, 0.3]\n")
    code = main(
        ["reach", "--surface", str(surface), "--plan-bases", "-o", str(tmp_path / "r.json")]
    )
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert code == 2 and "overlaps the table" in err
    assert "give the map a base pose off the table with --base x,y,yaw" in err


def test_a_walls_candidates_stand_in_front_of_its_face_facing_it():
    """A wall's rectangle edges are its ends and its top and bottom: candidates stood past
    a 1.5 m wall's end facing along it, and the 2 poses chosen covered 27 % of it (found by
    a review; 5 poses in front of it now leave 17 of its 555 points)."""
    import math

    from planner.reach.bases import WALL_ANGLE, BaseParams, candidates

    wall = Surface((1.5, 0.6), (0.8, 0.5, 0.4), yaw=-math.pi / 2, normal=(-1.0, 0.0, 0.0))
    params = BaseParams()
    footprint = np.array([0.67, 0.67])
    cands = candidates(wall, params, footprint)
    assert len(cands)
    facing = {round(float(c[2]), 6) for c in cands}  # facing +x, the face's -normal
    assert facing == {round(t, 6) for t in params.yaw_offsets}
    dist = 0.5 * footprint[0] + params.clearance
    assert np.allclose(cands[:, 0], 0.8 - dist)  # in front of the face, clear of it
    assert cands[:, 1].min() <= -1.0 + 1e-9 - params.overhang + params.spacing  # the whole length
    assert cands[:, 1].max() >= 0.5 + params.overhang - params.spacing
    tilted = Surface((0.5, 0.4), (0.5, -0.2, 0.7), normal=(0.0, -math.sin(0.5), math.cos(0.5)))
    assert 0.5 < WALL_ANGLE  # a 29 deg slope keeps the table's edge candidates
    assert len(candidates(tilted, params, footprint))
