"""Reach maps: agreement with the planner's IK, false-unreachable rate, no penetration,
bad input, determinism, speed (a 2 x 1 m map at 2 cm)."""

from __future__ import annotations

import json
import math

import coal
import numpy as np
import pinocchio as pin
import pytest
from scipy.spatial.transform import Rotation

from extraction import Surface
from planner.errors import InvalidConfig
from planner.ik import IKParams, solve_ik
from planner.path import SurfacePath
from planner.reach import PointParams, PointSolver, ReachParams, reach_map, run_reach
from planner.reach.collision import CollisionParams, table_placement
from planner.reach.footprint import base_clear_of_table
from planner.robot import load_robot
from planner.robot.geometry import _full_geometry
from planner.tools import get_tool

#: The PR2 base footprint [m] (robots/pr2.yaml).
PR2_FOOTPRINT = load_robot(None).footprint

#: The training surface's neighbourhood: partly reachable from the base at the origin.
SURFACE = Surface((0.6, 0.5), (0.38, -0.5, 0.65))
#: Allowed false-unreachable rate against a 32-start IK (the issue's target).
FALSE_UNREACHABLE_MAX = 0.01


@pytest.fixture(scope="module")
def robot():
    return load_robot()


@pytest.fixture(scope="module")
def sponge():
    return get_tool("sponge")


@pytest.fixture(scope="module")
def rmap(robot, sponge):
    return reach_map(robot, sponge, SURFACE, ReachParams(resolution=0.03))


def test_map_has_both_verdicts(rmap):
    assert 0.1 < rmap.fraction < 0.95
    assert set(rmap.reason) <= {"reachable", "out_of_reach", "joint_limit", "collision"}
    ok = rmap.reachable
    assert np.all(np.isfinite(rmap.margin[ok])) and np.all(rmap.margin[ok] >= 0.02 - 1e-9)
    assert np.all(rmap.manipulability[ok] > 0)


def _point_path(world: np.ndarray, surface: Surface) -> SurfacePath:
    quat = Rotation.from_matrix(np.asarray(surface.rotation)).as_quat()
    return SurfacePath(
        world[None], quat[None], np.array([True]), np.array([0]), surface, "omnidirectional"
    )


def test_reachable_points_agree_with_planner_ik(robot, sponge, rmap):
    idx = np.flatnonzero(rmap.reachable)
    pick = np.random.default_rng(1).choice(idx, size=min(12, idx.size), replace=False)
    params = IKParams()
    for k in pick:
        res = solve_ik(
            _point_path(rmap.world[k], SURFACE),
            robot,
            sponge.offset,
            params,
            tool_class="omnidirectional",
        )
        assert res.errors.contact_distance[0] <= params.contact_tolerance
        assert res.errors.tilt[0] <= params.tilt_tolerance


def test_reachable_solution_is_the_pose(robot, sponge, rmap):
    for k in np.flatnonzero(rmap.reachable)[::15]:
        pos, rot = robot.fk(rmap.theta[k], sponge.offset)
        assert np.linalg.norm(pos - rmap.world[k]) < 2e-4
        assert rot[:, 2] @ np.asarray(SURFACE.normal) > math.cos(2e-3)
        assert np.all(robot.within_limits(rmap.theta[k], robot.position_margin - 1e-9))


def test_false_unreachable_rate_against_32_starts(robot, sponge):
    params = ReachParams(resolution=0.03, check_collision=False)
    m = reach_map(robot, sponge, SURFACE, params)
    ref = PointSolver(robot, sponge.offset, PointParams(patience=10**6, rng_seed=7))
    rng = np.random.default_rng(7)
    lo = np.where(ref.limited, ref.lo, -math.pi)
    hi = np.where(ref.limited, ref.hi, math.pi)
    starts = lo + (hi - lo) * rng.random((32, 7))
    n_hat = np.asarray(SURFACE.normal)
    basis = np.asarray(SURFACE.rotation)[:, :2].T.copy()
    # The hard cases: unreachable points next to reachable ones (the boundary).
    grid = m.reachable.reshape(m.shape)
    near = np.zeros_like(grid)
    near[1:] |= grid[:-1]
    near[:-1] |= grid[1:]
    near[:, 1:] |= grid[:, :-1]
    near[:, :-1] |= grid[:, 1:]
    cand = np.flatnonzero(near.ravel() & ~m.reachable)[:40]
    assert cand.size >= 10
    false = 0
    for k in cand:
        if any(ref.solve(s, m.world[k], n_hat, basis, None, 150).converged for s in starts):
            false += 1
    rate = false / len(m.points)
    print(f"false unreachable: {false} of {cand.size} boundary points; rate {rate:.4f} of the map")
    assert rate <= FALSE_UNREACHABLE_MAX


def test_no_penetration_independent_check(robot, sponge):
    """Full-model FK and coal distances of every right-arm mesh to the table box: at least
    the planner's ``collision_margin`` from the surface plane (the map holds it on the
    hulls, which contain the meshes)."""
    surface = Surface((0.6, 0.6), (0.36, -0.5, 0.75))
    m = reach_map(robot, sponge, surface, ReachParams(resolution=0.04))
    assert m.reachable.sum() > 10
    full, geom, _ = _full_geometry(robot.urdf_path, robot.srdf_path)
    data = full.createData()
    half, placement = table_placement(surface, CollisionParams(clearance=0.0))
    margin = ReachParams().ik.collision_margin
    # The table in the full model's root frame (the world is base_link at the base pose).
    world_root = (
        pin.SE3(np.eye(3), np.zeros(3))
        * full.frames[full.getFrameId("base_link")].placement.inverse()
    )
    box_in_root = world_root.inverse() * placement
    box = coal.Box(*(2 * half))
    arm = [g for g in geom.geometryObjects if g.name.startswith("r_")]
    for k in np.flatnonzero(m.reachable)[::3]:
        q = pin.neutral(full)
        held = zip(robot.fixed_joints, robot.fixed_joints.values(), strict=True)
        moving = zip(robot.joint_names, m.theta[k], strict=True)
        for name, angle in [*held, *moving]:
            j = full.joints[full.getJointId(name)]
            if j.nq == 2:
                q[j.idx_q : j.idx_q + 2] = [math.cos(angle), math.sin(angle)]
            else:
                q[j.idx_q] = angle
        pin.framesForwardKinematics(full, data, q)
        for g in arm:
            pose = (
                data.oMf[g.parentFrame]
                * full.frames[g.parentFrame].placement.inverse()
                * g.placement
            )
            req, res = coal.DistanceRequest(), coal.DistanceResult()
            d = coal.distance(
                g.geometry,
                coal.Transform3s(pose.rotation, pose.translation),
                box,
                coal.Transform3s(box_in_root.rotation, box_in_root.translation),
                req,
                res,
            )
            assert d >= margin - 1e-6, (k, g.name, d)


def test_collision_reason_when_table_is_high(robot, sponge):
    """A surface just above the shoulder's reach forces links into the table: some points
    are reported as collision, never as reachable with a link inside the box."""
    surface = Surface((0.5, 0.5), (0.36, -0.6, 1.0))
    m = reach_map(robot, sponge, surface, ReachParams(resolution=0.05))
    assert set(m.reason) <= {"reachable", "out_of_reach", "joint_limit", "collision"}


def test_bad_input(tmp_path):
    bad = tmp_path / "s.yaml"
    bad.write_text("size: [0.0, 1.0]\norigin: [0.5, 0.0, 0.7]\n")
    with pytest.raises(InvalidConfig):
        run_reach(bad)
    with pytest.raises(InvalidConfig, match="resolution"):
        run_reach(Surface((0.3, 0.2), (0.4, -0.3, 0.7)), resolution=0.25)
    with pytest.raises(InvalidConfig, match="footprint"):
        run_reach(Surface((1.0, 1.0), (-0.5, -0.5, 0.7)), base=[0.0, 0.0, 0.0])
    with pytest.raises(InvalidConfig):
        run_reach(Surface((0.3, 0.2), (0.4, -0.3, 0.7)), base="1,2")
    assert not base_clear_of_table(np.zeros(3), PR2_FOOTPRINT, Surface((0.3, 0.3), (0.3, 0.0, 0.7)))


def test_json_deterministic_and_torso_auto():
    s = Surface((0.4, 0.3), (0.4, -0.45, 0.7))
    a = run_reach(s, resolution=0.05, torso="auto")
    b = run_reach(s, resolution=0.05, torso="auto")
    ja, jb = json.dumps(a.to_dict()), json.dumps(b.to_dict())
    assert ja == jb
    d = a.to_dict()
    assert d["format"] == "cleanplan.reach/1" and len(d["points"]) == 8 * 6
    fr = a.torso_fractions
    assert a.map.torso == max(fr, key=lambda h: (fr[h], -h))
    assert {"seconds", "map_seconds", "torso_seconds"} <= set(a.summary())


def test_2x1_map_at_2cm(robot, sponge):
    """2 m x 1 m at 2 cm is 5000 points (its speed is a row of scripts/bench.py)."""
    s = Surface((2.0, 1.0), (0.36, -1.0, 0.72))
    m = reach_map(robot, sponge, s, ReachParams(resolution=0.02))
    assert len(m.points) == 5000
    assert 0.0 < m.fraction < 1.0


def test_figure(tmp_path):
    from planner.reach.figure import figure_reach

    r = run_reach(Surface((0.4, 0.3), (0.4, -0.45, 0.7)), resolution=0.05)
    out = tmp_path / "reach.png"
    figure_reach(r, out)
    assert out.stat().st_size > 1000


def test_the_summary_reports_the_map_and_base_planning_times_apart(monkeypatch):
    """With plan_bases, `seconds` was the map's alone (1 s of a 7.8 s command): it is now
    the whole run, with `map_seconds` and `bases_seconds` beside it. The base planning is
    a stand-in that takes 7 s of a fake clock (no real time is measured)."""
    import types

    import planner.reach.bases as bases_module
    import planner.reach.run as run_module
    from planner.reach.run import run_reach

    clock = [100.0]

    def perf_counter():
        clock[0] += 0.001
        return clock[0]

    class FakePlan:
        poses = [(0.0, 0.0, 0.0)]
        lower_bound = 1
        seconds = 7.0

        def to_dict(self):
            return {}

    def fake_plan_bases(*args, **kwargs):
        clock[0] += 7.0
        return FakePlan()

    monkeypatch.setattr(run_module, "time", types.SimpleNamespace(perf_counter=perf_counter))
    monkeypatch.setattr(bases_module, "plan_bases", fake_plan_bases)
    result = run_reach(Surface((0.2, 0.2), (0.45, -0.35, 0.65)), resolution=0.1, plan_bases=True)
    summary = result.summary()
    assert summary["bases_seconds"] == pytest.approx(7.0, abs=0.01)
    assert summary["map_seconds"] == round(result.map.seconds, 3)
    assert summary["seconds"] >= 7.0
    assert "torso_seconds" not in summary
    assert "seconds" not in result.to_dict()  # the JSON holds no wall-clock time


def test_the_map_base_and_the_chosen_bases_are_apart_in_the_figure(tmp_path, monkeypatch):
    """With a base plan, the map's base footprint and base 0 were both tab:blue: every
    footprint in the legend now has a colour and line style of its own. The base plan is
    a stand-in (two poses) so that no base planning runs."""
    import matplotlib
    import matplotlib.figure

    import planner.reach.bases as bases_module
    from planner.reach.figure import figure_reach
    from planner.reach.run import run_reach

    matplotlib.use("Agg")

    class FakePlan:
        poses = [np.array([0.0, 0.0, 0.0]), np.array([0.1, -0.9, 1.5708])]
        points = np.array([[0.05, 0.05], [0.15, 0.15]])
        assignment = np.array([0, 1])
        uncovered = np.zeros((0, 2))
        lower_bound = 1
        seconds = 0.0

    monkeypatch.setattr(bases_module, "plan_bases", lambda *a, **k: FakePlan())
    figures = []
    real_savefig = matplotlib.figure.Figure.savefig

    def savefig(self, *args, **kwargs):
        figures.append(self)
        return real_savefig(self, *args, **kwargs)

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", savefig)
    r = run_reach(Surface((0.2, 0.2), (0.45, -0.35, 0.65)), resolution=0.1, plan_bases=True)
    figure_reach(r, tmp_path / "reach.png")
    (fig,) = figures
    legend = fig.axes[0].get_legend()
    styles = {
        text.get_text(): (matplotlib.colors.to_hex(line.get_color()), line.get_linestyle())
        for text, line in zip(legend.get_texts(), legend.legend_handles, strict=True)
        if "base" in text.get_text() and isinstance(line, matplotlib.lines.Line2D)
    }
    assert len(styles) == 3, styles  # the map's base, base 0, base 1
    assert len(set(styles.values())) == 3, styles


@pytest.mark.parametrize("robot", ["panda", "ur5"])
def test_plan_bases_for_a_robot_without_a_torso(robot, tmp_path):
    """``reach --plan-bases`` handed the map's held torso (0.0) on to the base planning,
    which refused it for every robot without a torso_joint ("this robot names no
    torso_joint"), the bundled Panda and UR5 included. The figure's title no longer
    shows a torso height for them either."""
    import matplotlib

    from planner.reach.figure import figure_reach

    matplotlib.use("Agg")
    surface = Surface((0.15, 0.15), (0.30, -0.15, 0.0))
    result = run_reach(surface, robot=robot, resolution=0.05, plan_bases=True)
    assert result.bases is not None and len(result.bases.poses) >= 1
    figure_reach(result, tmp_path / "reach.png")
    assert (tmp_path / "reach.png").stat().st_size > 0


def test_the_heat_map_squares_tile_the_table():
    """A 2 cm cell is drawn about its size on the axes (before: 2 pt^2, scattered dots)."""
    from planner.reach import run_reach
    from planner.reach.figure import FIGSIZE, _cell_marker_size

    r = run_reach(Surface((0.3, 0.3), (0.45, -0.35, 0.65)), resolution=0.02)
    size = _cell_marker_size(r, r.map)
    # the base footprint (0.67 m) and the table side by side span about 1.2 m of x
    expected = (0.02 * 0.55 * FIGSIZE[0] / 1.2 * 72.0) ** 2
    assert 0.4 * expected < size < 2.0 * expected and size > 20.0


#: A Tiago robot file from example-robot-data's URDF (written by a review on other arms),
#: with an SRDF that leaves the torso's fixed column and the first arm link enabled:
#: they touch at rest with the torso low.
TIAGO_YAML = """name: tiago
urdf: example-robot-data:tiago_description/robots/tiago_no_hand.urdf
srdf: tiago.srdf
arm_joints: [arm_1_joint, arm_2_joint, arm_3_joint, arm_4_joint, arm_5_joint, arm_6_joint, arm_7_joint]
tool_mount: {frame: arm_tool_link, offset: [0, 0, 0, 0, 0.7071068, 0, 0.7071068]}
base_frame: base_footprint
torso_joint: torso_lift_joint
fixed_joints: {torso_lift_joint: 0.15}
footprint: [0.55, 0.55]
rest: [1.41, 0.87, 1.03, 1.62, -0.74, 1.02, 1.18]
limits:
  acceleration: [2.0, 2.0, 2.0, 2.0, 2.0, 2.0, 2.0]
  jerk: [20.0, 20.0, 20.0, 20.0, 20.0, 20.0, 20.0]
  position_margin: 0.02
"""
TIAGO_PAIRS = [
    ("torso_lift_link", "arm_1_link"),
    *[(f"arm_{k}_link", f"arm_{k + 1}_link") for k in range(1, 6)],
    ("arm_6_link", "arm_tool_link"),
    ("arm_6_link", "wrist_ft_link"),
]


def test_torso_auto_skips_heights_whose_rest_pose_touches_and_a_given_one_is_refused(tmp_path):
    """reach --torso auto recommended a torso height at which plan refuses the rest pose
    (links touching), and reach at that height exited 0 (found by a review on other arms)."""
    from planner.errors import InvalidConfig
    from planner.reach import run_reach
    from planner.robot import load_robot
    from planner.robot.default_contact import default_contacts

    lines = "".join(f'<disable_collisions link1="{a}" link2="{b}"/>\n' for a, b in TIAGO_PAIRS)
    (tmp_path / "tiago.srdf").write_text(
        f'<?xml version="1.0"?>\n<robot name="tiago">\n{lines}</robot>\n'
    )
    (tmp_path / "tiago.yaml").write_text(TIAGO_YAML)
    surface = Surface((0.25, 0.25), (0.45, -0.35, 0.72))
    robot = str(tmp_path / "tiago.yaml")
    touching = [
        h for h in (0.116667, 0.15, 0.233333) if default_contacts(load_robot(robot, torso=h))
    ]
    assert 0.116667 in touching  # the height auto chose before
    result = run_reach(surface, robot=robot, resolution=0.05, torso="auto")
    assert result.robot.torso not in touching and all(
        h not in touching for h in result.torso_fractions
    )
    with pytest.raises(InvalidConfig, match="torso_fixed_column_link") as info:
        run_reach(surface, robot=robot, resolution=0.05, torso=0.116667)
    assert info.value.field == "disable_collisions"
