"""Multi-base plans: the split into patches, and a 0.8 x 0.5 m table planned from two given
base poses, checked by ``planner.check`` and by an independent table-collision replay on
the full URDF model. The 1.2 x 0.8 m table (given and auto bases) runs with
CLEANPLAN_SLOW=1."""

from __future__ import annotations

import dataclasses
import json
import os
from functools import cache
from importlib import resources
from types import SimpleNamespace

import coal
import numpy as np
import pinocchio as pin
import pytest

from extraction import Surface, load_demonstration, load_surface
from extraction.extract import extract_pattern
from planner.check import check_plan
from planner.path import SurfacePath
from planner.pipeline import PlanOptions
from planner.reach.collision import CollisionParams, table_placement
from planner.reach.grid import surface_grid
from planner.reach.multi import MULTI_FORMAT, multi_to_json, plan_multi, write_multi_plan
from planner.reach.patches import PatchParams, _split, cell_index, eroded, split_path
from planner.robot import base_placement, find_urdf
from planner.robot.geometry import package_dirs
from planner.tiling import TilingParams

SLOW = bool(os.environ.get("CLEANPLAN_SLOW"))
#: The fast table: 0.8 x 0.5 m at 0.72 m, two bases on its long edges (the auto planner's
#: choice with ``free_edges=("y_min", "y_max")``), 3 cm from it.
SMALL_TABLE = Surface((0.8, 0.5), (0.9, -0.4, 0.72))
SMALL_POSES = [[1.1, -0.765, np.pi / 2], [1.4, 0.465, -np.pi / 2]]
TABLE = Surface((1.2, 0.8), (1.0, -0.4, 0.72))
#: Base poses along the table's free edges (the former per-candidate-map planner's choice).
POSES = [
    [1.3, -0.765, np.pi / 2],
    [1.4, -0.765, np.pi / 2],
    [1.6, -0.765, np.pi / 2],
    [2.565, -0.3, np.pi],
    [1.9, 0.765, -np.pi / 2],
    [1.8, 0.765, -np.pi / 2],
    [1.5, 0.765, -np.pi / 2],
    [0.635, 0.1, 0.0],
]
#: Coarser waypoints than the default 5 mm keep the test fast; coverage is unaffected.
FAST_OPTIONS = PlanOptions(tiling=TilingParams(resample_step=0.01))
#: Every this many trajectory samples is replayed against the table (every 50 ms at
#: the default 100 Hz).
COLLISION_EVERY = 5


@cache
def sponge_pattern():
    samples = resources.files("extraction.samples")
    demo = load_demonstration(samples / "sponge.csv")
    return extract_pattern(demo, load_surface(samples / "training.yaml")).pattern


def _line_path(surface: Surface, y: float, n: int = 50) -> SurfacePath:
    xs = np.linspace(0.01, surface.size[0] - 0.01, n)
    local = np.column_stack([xs, np.full(n, y), np.zeros(n)])
    local = np.vstack([local[:1] + [0, 0, 0.05], local, local[-1:] + [0, 0, 0.05]])
    return SurfacePath(
        position=surface.to_world(local),
        orientation=np.tile([0.0, 0.0, 0.0, 1.0], (n + 2, 1)),
        contact=np.r_[False, np.ones(n, bool), False],
        stroke=np.r_[-1, np.zeros(n, int), -1],
        surface=surface,
        tool_class="omnidirectional",
    )


def test_eroded_and_cell_index():
    mask = np.ones((4, 5), bool)
    mask[2, 2] = False
    out = eroded(mask.ravel(), (4, 5), 1).reshape(4, 5)
    assert not out[1:4, 1:4].any() and out[0, 0] and out[:, 0].all()
    idx = cell_index(np.array([[0.0, 0.0], [0.49, 0.39], [9.0, -1.0]]), (4, 5), (0.1, 0.1))
    assert idx.tolist() == [0, 3 * 5 + 4, 4]


def test_split_overlaps_by_the_margin():
    arc = np.linspace(0.0, 1.0, 101)
    ok = np.zeros((2, 101), bool)
    ok[0, :60] = True
    ok[1, 40:] = True
    pieces, missed = _split(ok, arc, 0.03)
    assert missed.size == 0
    (b0, s0, e0), (b1, s1, e1) = pieces
    assert (b0, s0, e0) == (0, 0, 60) and b1 == 1 and e1 == 101
    assert arc[e0 - 1] - arc[s1] >= 0.03 - 1e-12
    ok[:, 70:75] = False
    ok[1, 40:] = True
    ok[1, 70:75] = False
    _, missed = _split(ok, arc, 0.03)
    assert missed.tolist() == [70, 71, 72, 73, 74]


def test_split_path_whole_and_split_strokes():
    surf = Surface((1.0, 0.4), (1.0, -0.2, 0.72))
    shape, cell, pts = surface_grid(surf, 0.02)
    reach = np.zeros((2, len(pts)), bool)
    reach[0] = pts[:, 0] < 0.6
    reach[1] = pts[:, 0] > 0.4
    a = _line_path(surf, 0.1)
    b = _line_path(surf, 0.3)
    both = SurfacePath(
        np.vstack([a.position, b.position]),
        np.vstack([a.orientation, b.orientation]),
        np.r_[a.contact, b.contact],
        np.r_[a.stroke, np.where(b.stroke >= 0, 1, -1)],
        surf,
        "omnidirectional",
    )
    params = PatchParams(stroke_overlap=0.03, erosion=1)
    patches = split_path(both, surf, reach, shape, cell, None, params)
    assert patches.split_strokes == (0, 1) and patches.unreached.size == 0
    for patch in patches.paths:
        assert patch is not None and patch.n_strokes == 2
        lifts = ~patch.contact
        assert np.all(patch.stroke[lifts] == -1)
        heights = surf.to_surface(np.asarray(patch.position))[:, 2]
        assert np.allclose(heights[lifts], params.lift_height)
        assert np.allclose(heights[~lifts], 0.0)
    x0 = surf.to_surface(np.asarray(patches.paths[0].position))[patches.paths[0].contact, 0]
    x1 = surf.to_surface(np.asarray(patches.paths[1].position))[patches.paths[1].contact, 0]
    assert x0.max() - x1.min() >= 0.03 - 1e-9
    # one base reaching everything takes whole strokes
    whole = split_path(both, surf, reach[:1] | True, shape, cell, None, params)
    assert whole.split_strokes == () and whole.pieces[0] == ((1, 50), (53, 102))


def _full_model_table_check(segment, surface: Surface, every: int) -> list[int]:
    """Sample indices (every ``every``-th) at which an arm link of the FULL URDF model
    (its own FK, its own meshes, the base placed by the segment's pose) penetrates the
    table box under ``surface``: independent of the reduced model the planner uses."""
    urdf = find_urdf(segment.plan.robot.urdf)
    full = pin.buildModelFromUrdf(str(urdf))
    geom = pin.buildGeomFromUrdf(
        full, str(urdf), pin.GeometryType.COLLISION, package_dirs=package_dirs(urdf)
    )
    gdata = geom.createData()
    data = full.createData()
    q = pin.neutral(full)
    q[full.joints[full.getJointId("torso_lift_joint")].idx_q] = segment.plan.robot.torso
    pin.framesForwardKinematics(full, data, q)
    world = base_placement(segment.base_pose) * data.oMf[full.getFrameId("base_link")].inverse()
    half, table = table_placement(surface, CollisionParams(clearance=0.0))
    box = coal.Box(*(2.0 * half))
    table_tf = coal.Transform3s(table.rotation, table.translation)
    arm = [
        k
        for k, g in enumerate(geom.geometryObjects)
        if full.frames[g.parentFrame].name.startswith("r_")
    ]
    idx_q = [full.joints[full.getJointId(n)] for n in segment.plan.robot.joint_names]
    hits = []
    positions = segment.plan.trajectory.positions
    for s in range(0, len(positions), every):
        for jm, angle in zip(idx_q, positions[s], strict=True):
            if jm.nq == 2:
                q[jm.idx_q : jm.idx_q + 2] = (np.cos(angle), np.sin(angle))
            else:
                q[jm.idx_q] = angle
        pin.forwardKinematics(full, data, q)
        pin.updateGeometryPlacements(full, data, geom, gdata)
        for k in arm:
            m = world * gdata.oMg[k]
            req, res = coal.CollisionRequest(), coal.CollisionResult()
            tf = coal.Transform3s(m.rotation, m.translation)
            if coal.collide(geom.geometryObjects[k].geometry, tf, box, table_tf, req, res):
                hits.append(s)
                break
    return hits


@pytest.fixture(scope="module")
def multi_file(tmp_path_factory):
    multi = plan_multi(sponge_pattern(), SMALL_TABLE, FAST_OPTIONS, bases=SMALL_POSES)
    out = tmp_path_factory.mktemp("multi") / "multi.json"
    write_multi_plan(multi, out)
    return multi, out


def _check_multi(multi, out, n_bases):
    data = json.loads(out.read_text())
    assert data["format"] == MULTI_FORMAT
    assert len(data["segments"]) == len(multi.segments) >= 2
    assert data["report"]["bases"] == n_bases
    assert out.read_text() == multi_to_json(multi)
    report = check_plan(out)
    assert report.passed, report.table()
    assert report["coverage"].value >= 0.97
    assert multi.coverage >= 0.97
    assert data["report"]["coverage"] == pytest.approx(multi.coverage, abs=1e-6)


def test_multi_plan_passes_the_check_and_covers(multi_file):
    _check_multi(*multi_file, len(SMALL_POSES))


def test_the_check_holds_the_union_coverage_to_what_the_plan_reports(multi_file, tmp_path):
    """The union's report.coverage was never compared with the union the check measures:
    a plan claiming more than it covers passed."""
    _, out = multi_file
    report = check_plan(out)
    assert report["coverage_reported"].passed and report["coverage_reported"].value <= 0.005
    data = json.loads(out.read_text())
    for point in data["segments"][-1]["trajectory"]["points"]:
        point["contact"] = False  # the last segment cleans nothing; the report still claims
    (tmp_path / "claims.json").write_text(json.dumps(data))
    tampered = check_plan(tmp_path / "claims.json")
    shortfall = data["report"]["coverage"] - tampered["coverage"].value
    assert shortfall > 0.05 and not tampered["coverage_reported"].passed
    assert tampered["coverage_reported"].value == pytest.approx(shortfall)
    data["report"]["coverage"] = "all"
    (tmp_path / "bad.json").write_text(json.dumps(data))
    from planner.errors import InvalidConfig

    with pytest.raises(InvalidConfig, match="report.coverage"):
        check_plan(tmp_path / "bad.json")


def test_a_one_segment_multi_plan_is_judged_as_a_union(multi_file, tmp_path):
    """``--bases`` with one pose writes a multi-segment file of one segment: its
    report.coverage was never compared (the check took it for a single trajectory)."""
    _, out = multi_file
    data = json.loads(out.read_text())
    data["segments"] = data["segments"][:1]  # the report still claims the whole union
    (tmp_path / "one.json").write_text(json.dumps(data))
    report = check_plan(tmp_path / "one.json")
    assert {"s0.coverage", "coverage", "coverage_reported"} <= {i.name for i in report.items}
    assert not report["coverage_reported"].passed
    assert report["coverage_reported"].value == pytest.approx(
        data["report"]["coverage"] - report["coverage"].value
    )


def test_no_arm_link_penetrates_the_table(multi_file):
    """Every segment, every COLLISION_EVERY-th sample (rest approach and return included),
    replayed on the full URDF model against the table."""
    multi, _ = multi_file
    assert len(multi.segments) == len(SMALL_POSES)
    for seg in multi.segments:
        hits = _full_model_table_check(seg, SMALL_TABLE, COLLISION_EVERY)
        assert not hits, (seg.base_index, hits[:5])


def test_full_model_check_sees_the_old_rest_in_the_table(multi_file):
    """The independent check can fail: the former rest pose is inside this table."""
    multi, _ = multi_file
    seg = multi.segments[0]
    old = np.array([[-0.5, 0.3, -1.4, -1.6, 0.0, -1.1, 0.0]])
    plan = SimpleNamespace(robot=seg.plan.robot, trajectory=SimpleNamespace(positions=old))
    fake = SimpleNamespace(plan=plan, base_pose=seg.base_pose)
    assert _full_model_table_check(fake, SMALL_TABLE, 1) == [0]


def test_bad_bases_are_invalid_config():
    from planner.errors import InvalidConfig

    with pytest.raises(InvalidConfig):
        plan_multi(sponge_pattern(), TABLE, FAST_OPTIONS, bases=[[1.5, 0.0, 0.0]])
    with pytest.raises(InvalidConfig):
        plan_multi(sponge_pattern(), TABLE, FAST_OPTIONS, bases="everywhere")
    # a pose listed twice (a turn apart too) was planned as a second, empty base
    twice = [SMALL_POSES[0], SMALL_POSES[1], [*SMALL_POSES[0][:2], SMALL_POSES[0][2] - 2 * np.pi]]
    with pytest.raises(InvalidConfig, match="is bases\\[0\\] again") as info:
        plan_multi(sponge_pattern(), SMALL_TABLE, FAST_OPTIONS, bases=twice)
    assert info.value.field == "bases[2]"
    # pi and -pi rounded to 8 decimals: one pose
    rounded = [SMALL_POSES[0], SMALL_POSES[1], [*SMALL_POSES[0][:2], SMALL_POSES[0][2] + 2e-7]]
    with pytest.raises(InvalidConfig, match="is bases\\[0\\] again"):
        plan_multi(sponge_pattern(), SMALL_TABLE, FAST_OPTIONS, bases=rounded)
    with pytest.raises(InvalidConfig, match="more than a turn") as info:
        plan_multi(sponge_pattern(), SMALL_TABLE, FAST_OPTIONS, bases=[[1.1, -0.765, 90.0]])


@pytest.mark.skipif(not SLOW, reason="set CLEANPLAN_SLOW=1")
def test_large_table_given_bases(tmp_path):
    multi = plan_multi(sponge_pattern(), TABLE, FAST_OPTIONS, bases=POSES)
    write_multi_plan(multi, tmp_path / "m.json")
    _check_multi(multi, tmp_path / "m.json", len(POSES))
    for seg in multi.segments:
        hits = _full_model_table_check(seg, TABLE, COLLISION_EVERY)
        assert not hits, (seg.base_index, hits[:5])


@pytest.mark.skipif(not SLOW, reason="set CLEANPLAN_SLOW=1")
def test_auto_bases_table_deterministic(tmp_path):
    opts = dataclasses.replace(FAST_OPTIONS)
    a = plan_multi(sponge_pattern(), TABLE, opts)
    b = plan_multi(sponge_pattern(), TABLE, opts)
    print(len(a.poses), a.coverage, a.seconds)
    assert multi_to_json(a) == multi_to_json(b)
    write_multi_plan(a, tmp_path / "m.json")
    assert check_plan(tmp_path / "m.json").passed
    assert a.coverage >= 0.97
    for seg in a.segments:
        assert not _full_model_table_check(seg, TABLE, COLLISION_EVERY), seg.base_index


def test_repairs_that_leave_no_patch_end_in_the_last_miss(monkeypatch):
    """Every patch failing near its base: the repairs took each base's reach away and
    plan_multi returned a plan of zero segments (``plan --bases auto`` exit 0, an empty
    file the check refuses; ``--figure`` an IndexError). It now raises the last miss."""
    import planner.reach.multi as multi_module
    from planner.errors import UnreachableWaypoint

    def nearest_miss(patch, surface, tool, options, tool_class=None):
        xy = np.asarray(patch.position)[:, :2] - np.asarray(options.base_pose[:2])
        k = int(np.argmin(np.linalg.norm(xy, axis=1)))
        raise UnreachableWaypoint(k, 0, patch.position[k], joint="j", residual=0.01)

    monkeypatch.setattr(multi_module, "plan_path", nearest_miss)
    with pytest.raises(UnreachableWaypoint, match="unreachable"):
        plan_multi(sponge_pattern(), SMALL_TABLE, FAST_OPTIONS, bases=SMALL_POSES)


def test_a_collision_or_a_timing_failure_in_a_patch_is_repaired_not_fatal(monkeypatch):
    """A patch's plan that ended in a collision at a waypoint, or in any other infeasible
    plan (a transition), aborted the whole multi-base plan after every earlier segment
    had been planned: only an unreachable waypoint was repaired (found by a review: a
    1.5 x 0.6 m wall, the PR2's upper arm at its torso margin). A collision now takes the
    cells around its waypoint from that base, a failure that names no place the patch's."""
    import planner.reach.multi as multi_module
    from planner.errors import CollisionUnavoidable, TimingInfeasible

    real = multi_module.plan_path
    failed: list[int] = []

    def first_attempts_fail(patch, surface, tool, options, tool_class=None):
        b = SMALL_POSES.index(list(options.base_pose))
        if b not in failed:
            failed.append(b)
            if b == 0:
                raise CollisionUnavoidable(
                    "waypoint 3", ("torso_lift_link", "r_upper_arm_link"), 0.0031, 0.002, index=3
                )
            raise TimingInfeasible(4, "transition leg 1 dips below the surface")
        return real(patch, surface, tool, options, tool_class=tool_class)

    monkeypatch.setattr(multi_module, "plan_path", first_attempts_fail)
    said: list[str] = []
    multi = plan_multi(
        sponge_pattern(), SMALL_TABLE, FAST_OPTIONS, bases=SMALL_POSES, progress=said.append
    )
    repairs = [line for line in said if line.startswith("repair: ")]
    assert repairs[0].startswith("repair: base 0 fails (") and "torso_lift_link" in repairs[0]
    assert repairs[1].startswith("repair: base 1 fails (") and "dips below" in repairs[1]
    assert multi.segments and 0.0 < multi.coverage < 1.0 and len(multi.unreached_points)


def test_a_repeated_collision_repair_widens():
    """A base meeting the same collision again (a lift between two pieces moves with the
    cut) loses twice as wide a disc each time: 30 repairs of a review's wall ended in the
    collision. Repairs elsewhere do not widen it (widening on every repair of the base
    left that wall 1.1 % covered)."""
    from types import SimpleNamespace

    from planner.errors import CollisionUnavoidable
    from planner.reach.multi import MultiParams, _repaired

    points = np.array(
        [[x, y] for y in np.arange(0.01, 0.5, 0.02) for x in np.arange(0.01, 0.8, 0.02)]
    )
    grid = SimpleNamespace(points=points, cell=(0.02, 0.02))
    patch = _line_path(SMALL_TABLE, 0.25)
    exc = CollisionUnavoidable("waypoint 5", ("a", "b"), 0.003, 0.002, index=5)

    def dropped(repairs):
        params = MultiParams()
        keep, where = _repaired(exc, patch, 0, SMALL_POSES[0], SMALL_TABLE, grid, params, repairs)
        return int(np.count_nonzero(~keep)), where

    first, (x, y) = dropped(())
    again = [dropped([(0, x, y)] * k)[0] for k in range(1, 4)]
    assert 0 < first < again[0] < again[1] < again[2]
    # repairs elsewhere, or of another base, do not widen it
    assert dropped([(0, x + 0.3, y)] * 3)[0] == first == dropped([(1, x, y)] * 3)[0]


def test_a_base_whose_rest_pose_collides_loses_all_its_cells():
    """Every plan from such a base starts at its rest pose: repairing its patch alone
    was tried again and again (a re-review's wall, 3 repairs to no effect)."""
    from types import SimpleNamespace

    from planner.errors import CollisionUnavoidable
    from planner.reach.multi import MultiParams, _repaired

    points = np.array(
        [[x, y] for y in np.arange(0.01, 0.5, 0.02) for x in np.arange(0.01, 0.8, 0.02)]
    )
    grid = SimpleNamespace(points=points, cell=(0.02, 0.02))
    exc = CollisionUnavoidable("the rest pose", ("r_forearm_link", "table"), -0.0017, 0.0)
    keep, _ = _repaired(
        exc, _line_path(SMALL_TABLE, 0.25), 0, SMALL_POSES[0], SMALL_TABLE, grid, MultiParams()
    )
    assert not keep.any()
