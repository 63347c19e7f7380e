"""Acceptance on every bundled robot: level, tilted and vertical surfaces, all six tools.

``CLEANPLAN_N_ROBOT_PLAN`` cases (default 18: each of the 3 robots x 3 orientations twice;
at least 300 for a release check). Case i takes robot ``ROBOTS[i % 3]``, orientation
``ORIENTATIONS[(i // 3) % 3]`` and tool ``TOOLS[(i // 9) % 6]``, so every robot meets every
orientation and, from 54 cases on, every tool. Each case draws a surface around the
robot's ``workspace`` (its robot file), of random size and pose:

* ``level``: normal up, yaw up to +-0.3 rad;
* ``tilted``: the normal tilted 10-45 deg about a random horizontal axis;
* ``vertical``: a wall (normal horizontal) facing the robot's base, beyond and above the
  workspace,

and keeps the first draw whose reach map (the planner's own reach code, collision
included, at ``cleanplan reach``'s default 2 cm resolution, after a 5 cm one that rejects
most draws cheaply) says every grid point is reachable: the suite is about plans on
surfaces the arm reaches, placed as a user of the product would place them after
running ``cleanplan reach``, as :mod:`test_plan_acceptance` is for the PR2's table
region. (A 5 cm map alone looks at points 2.5 cm inside the edges: 10 of the 14 draws
that ended in ``UnreachableWaypoint`` with it were flagged at 2 cm, at the edge band
where the tool's contact point works.) A draw whose
table stands over the robot's base footprint (``cleanplan reach`` and ``plan`` refuse it,
exit 2; 6 of the first 300 cases' PR2 draws did) or whose
table or wall holds a link of the robot's rest pose (the planner's own rest-pose check,
:func:`planner.pipeline.rest_collision`) is drawn again: a robot cannot stand at rest
inside a wall, so that scene is physically impossible, not a hard case. The verdict is
not the planner's: every plan is written and re-checked by ``cleanplan check``'s
:func:`planner.check.check_plan` with its default tolerances. Each case must pass the
check or end in a typed :class:`~planner.errors.PlanningError`; anything else is a crash.
Set ``CLEANPLAN_ROBOT_PLAN_REPORT`` to a file name for the per-case records and summary
(rewritten after every case),
``CLEANPLAN_ROBOT_PLAN_SHARD=k/m`` to run only the cases i with i % m == k (one
process per core; ``scripts/plan_suite_report.py`` merges the shards' reports), and
``CLEANPLAN_ROBOT_PLAN_CASES=17,71,...`` to run only those case indices (of the N).
"""

from __future__ import annotations

import json
import math
import os
import time
import traceback
from dataclasses import asdict, dataclass
from importlib.resources import files
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from extraction import CleaningPattern, Surface, extract_pattern, load_demonstration, load_surface
from planner.check import check_plan
from planner.errors import PlanningError
from planner.pipeline import PlanOptions, plan_pattern, rest_collision, write_plan
from planner.reach.footprint import base_clear_of_table
from planner.reach.grid import ReachParams, reach_map
from planner.robot import load_robot
from planner.tools import get_tool

N_CASES = int(os.environ.get("CLEANPLAN_N_ROBOT_PLAN", "18"))
REPORT = os.environ.get("CLEANPLAN_ROBOT_PLAN_REPORT")
SHARD, SHARDS = (int(v) for v in os.environ.get("CLEANPLAN_ROBOT_PLAN_SHARD", "0/1").split("/"))
#: Only these case indices, when set (comma-separated), e.g. to re-run a report's failures.
ONLY = {int(v) for v in os.environ.get("CLEANPLAN_ROBOT_PLAN_CASES", "").split(",") if v.strip()}

#: Seed of the suite (case i draws from ``default_rng([SUITE_SEED, i])``).
SUITE_SEED = 909
ROBOTS = ("pr2", "panda", "ur5")
ORIENTATIONS = ("level", "tilted", "vertical")
TOOLS = ("sponge", "sweeper", "scrubber", "squeegee", "duster", "lint_roller")
SAMPLES = files("extraction.samples")

#: Surface sides are drawn from this range [m].
SIDES = (0.15, 0.30)
#: The level and tilted surfaces' centres lie within this box around the workspace
#: centre (the workspace corner plus half a 0.3 x 0.4 m surface) [m].
JITTER = (0.10, 0.12, 0.05)
#: Tilt of a tilted surface's normal from vertical [rad].
TILT = (math.radians(10.0), math.radians(45.0))
#: A wall's centre: this far beyond the workspace centre, away from the base [m], and
#: this far above it [m].
WALL_BEYOND = (0.05, 0.20)
WALL_ABOVE = (0.15, 0.35)
#: A wall faces the base within this angle [rad].
WALL_FACING = math.radians(30.0)
#: Draws per case before the case is recorded as "no reachable surface".
MAX_DRAWS = 40
#: Resolution of the coarse reach map that screens a draw first [m]; a draw it passes is
#: screened again at ``ReachParams().resolution`` (2 cm, ``cleanplan reach``'s default).
SCREEN_RESOLUTION = 0.05
#: Pass bar: fraction of cases whose plan passes the check (the rest typed errors).
PASS_RATE_MIN = 0.99


def _centre(robot) -> np.ndarray:
    return np.asarray(robot.workspace) + np.array([0.15, 0.20, 0.0])


def draw_surface(robot, orientation: str, rng: np.random.Generator) -> Surface:
    """One random surface of ``orientation`` around ``robot``'s workspace (world frame)."""
    length, width = (float(v) for v in rng.uniform(*SIDES, 2))
    centre = _centre(robot)
    yaw = float(rng.uniform(-0.3, 0.3))
    if orientation == "vertical":
        base = np.array([*robot.base_pose[:2], centre[2]])
        away = (centre - base) * np.array([1.0, 1.0, 0.0])
        away /= np.linalg.norm(away)
        centre = centre + away * rng.uniform(*WALL_BEYOND)
        centre[2] += rng.uniform(*WALL_ABOVE)
        facing = math.atan2(-away[1], -away[0]) + rng.uniform(-WALL_FACING, WALL_FACING)
        normal = np.array([math.cos(facing), math.sin(facing), 0.0])
        yaw = facing + math.pi / 2.0  # x along the wall, horizontal
    else:
        centre = centre + rng.uniform(-1.0, 1.0, 3) * np.array(JITTER)
        normal = np.array([0.0, 0.0, 1.0])
        if orientation == "tilted":
            angle = float(rng.uniform(-math.pi, math.pi))
            axis = np.array([math.cos(angle), math.sin(angle), 0.0])
            normal = Rotation.from_rotvec(float(rng.uniform(*TILT)) * axis).apply(normal)
    probe = Surface((length, width), (0.0, 0.0, 0.0), yaw, tuple(float(v) for v in normal))
    origin = centre - np.asarray(probe.rotation)[:, :2] @ np.array([length / 2, width / 2])
    return Surface((length, width), tuple(float(v) for v in origin), yaw, probe.normal)


def reachable_surface(robot, tool, orientation: str, rng: np.random.Generator):
    """The first draw clear of the base footprint and of the rest pose that the coarse and
    the default reach maps reach everywhere, or ``None``."""
    screens = (ReachParams(resolution=SCREEN_RESOLUTION), ReachParams())
    for _ in range(MAX_DRAWS):
        surface = draw_surface(robot, orientation, rng)
        if not base_clear_of_table(robot.base_pose, robot.footprint, surface):
            continue
        if rest_collision(robot, surface) is not None:
            continue
        if all(reach_map(robot, tool, surface, p).fraction == 1.0 for p in screens):
            return surface
    return None


@dataclass
class Outcome:
    """One case: ``outcome`` is passed, failed, typed, no_surface or crash."""

    case: int
    robot: str
    orientation: str
    tool: str
    outcome: str = "crash"
    surface: dict | None = None
    message: str = ""
    failed: tuple[str, ...] = ()
    contact: float = math.nan
    tilt: float = math.nan
    velocity: float = math.nan
    acceleration: float = math.nan
    table_clearance: float = math.nan
    self_clearance: float = math.nan
    coverage: float = math.nan
    plan_seconds: float = math.nan


@pytest.fixture(scope="module")
def patterns() -> dict[str, CleaningPattern]:
    training = load_surface(str(SAMPLES / "training.yaml"))
    return {
        t: extract_pattern(load_demonstration(str(SAMPLES / f"{t}.csv")), training).pattern
        for t in TOOLS
    }


@pytest.fixture(scope="module")
def robots() -> dict:
    return {name: load_robot(name) for name in ROBOTS}


def _value(report, name: str) -> float:
    try:
        return float(report[name].value)
    except KeyError:
        return math.nan


def run_case(i: int, patterns, robots, folder: Path) -> Outcome:
    """Draw, plan, write and check case ``i``; every exception is classified."""
    name = ROBOTS[i % len(ROBOTS)]
    orientation = ORIENTATIONS[(i // len(ROBOTS)) % len(ORIENTATIONS)]
    tool = TOOLS[(i // (len(ROBOTS) * len(ORIENTATIONS))) % len(TOOLS)]
    out = Outcome(i, name, orientation, tool)
    rng = np.random.default_rng([SUITE_SEED, i])
    try:
        surface = reachable_surface(robots[name], get_tool(tool), orientation, rng)
        if surface is None:
            out.outcome = "no_surface"
            return out
        out.surface = surface.to_dict()
        t0 = time.perf_counter()
        try:
            plan = plan_pattern(patterns[tool], surface, PlanOptions(tool=tool, robot=name))
        except PlanningError as exc:
            out.outcome, out.message = "typed", f"{type(exc).__name__}: {exc}"
            return out
        out.plan_seconds = time.perf_counter() - t0
        file = folder / f"case{i}.json"
        write_plan(plan, file)
        report = check_plan(file)
        file.unlink()
    except Exception:
        out.message = traceback.format_exc()
        return out
    out.failed = tuple(report.failed)
    for key, item in (
        ("contact", "contact_distance"),
        ("tilt", "contact_tilt"),
        ("velocity", "velocity_resampled"),
        ("acceleration", "acceleration_resampled"),
        ("table_clearance", "table_clearance"),
        ("self_clearance", "self_clearance"),
        ("coverage", "coverage"),
    ):
        setattr(out, key, _value(report, item))
    out.outcome = "passed" if report.passed else "failed"
    return out


def summarize(results: list[Outcome], seconds: float) -> dict:
    """Counts per robot and orientation, worst values over the checked plans."""
    checked = [r for r in results if r.outcome in ("passed", "failed")]

    def worst(key: str, fn=max):
        vals = [getattr(r, key) for r in checked if math.isfinite(getattr(r, key))]
        return float(fn(vals)) if vals else None

    kinds = ("passed", "failed", "typed", "no_surface", "crash")
    by = {
        f"{rob}/{ori}": {
            k: sum(r.outcome == k for r in results if (r.robot, r.orientation) == (rob, ori))
            for k in kinds
        }
        for rob in ROBOTS
        for ori in ORIENTATIONS
    }
    tilt = worst("tilt")
    return {
        "cases": len(results),
        "seconds": round(seconds, 1),
        "counts": {k: sum(r.outcome == k for r in results) for k in kinds},
        "by_robot_orientation": by,
        "worst": {
            "contact_m": worst("contact"),
            "tilt_deg": None if tilt is None else math.degrees(tilt),
            "velocity_x_limit": worst("velocity"),
            "acceleration_x_limit": worst("acceleration"),
            "table_clearance_m": worst("table_clearance", min),
            "self_clearance_m": worst("self_clearance", min),
            "coverage_min": worst("coverage", min),
        },
    }


def test_every_robot_plans_level_tilted_and_vertical_surfaces(patterns, robots, tmp_path):
    t0 = time.perf_counter()
    cases = [i for i in range(N_CASES) if i % SHARDS == SHARD and (not ONLY or i in ONLY)]
    results: list[Outcome] = []
    for i in cases:  # the report is rewritten after every case: a long run can be read early
        results.append(run_case(i, patterns, robots, tmp_path))
        summary = summarize(results, time.perf_counter() - t0)
        if REPORT:
            report = {"summary": summary, "cases": [asdict(r) for r in results]}
            Path(REPORT).write_text(json.dumps(report, indent=1))
    summary = summarize(results, time.perf_counter() - t0)
    print(json.dumps(summary, indent=1))
    crashes = [r for r in results if r.outcome == "crash"]
    assert not crashes, crashes[0].message
    failed = [r for r in results if r.outcome == "failed"]
    assert not failed, [(r.case, r.robot, r.orientation, r.tool, r.failed) for r in failed]
    screened = [r for r in results if r.outcome != "no_surface"]
    assert len(screened) >= 0.9 * len(results), summary["counts"]
    passed = sum(r.outcome == "passed" for r in screened)
    assert passed >= PASS_RATE_MIN * len(screened) - 1, summary["counts"]
    for rob in ROBOTS:  # every robot plans something
        assert (
            SHARDS > 1 or ONLY or any(r.robot == rob and r.outcome == "passed" for r in results)
        ), rob


@pytest.mark.parametrize("orientation", ORIENTATIONS)
@pytest.mark.parametrize("name", ROBOTS)
def test_draws_are_of_their_orientation(name, orientation, robots):
    """The generator itself: normals of the right kind, sides in range, seeded."""
    robot = robots[name]
    a = draw_surface(robot, orientation, np.random.default_rng(1))
    b = draw_surface(robot, orientation, np.random.default_rng(1))
    assert a == b
    nz = a.normal[2]
    if orientation == "level":
        assert nz == 1.0
    elif orientation == "tilted":
        assert math.cos(TILT[1]) - 1e-9 <= nz <= math.cos(TILT[0]) + 1e-9
    else:
        assert abs(nz) < 1e-9
        # a wall faces the base: its normal points back toward the robot
        centre = a.to_world(np.array([[a.size[0] / 2, a.size[1] / 2, 0.0]]))[0]
        toward = np.array([*robot.base_pose[:2], centre[2]]) - centre
        assert float(np.dot(toward, a.normal)) > 0.0
    assert all(SIDES[0] <= s <= SIDES[1] for s in a.size)


#: The wall the screen kept for case 161 before it asked for the rest pose: the UR5's
#: wrist at rest is 24.6 mm inside it.
WALL_IN_REST = Surface(
    (0.17358083323337986, 0.27002106514737056),
    (0.4710361570305059, 0.1922931679023258, 0.20316674593628814),
    -1.1816309758165238,
    (-0.9252260615453486, -0.3794163083438598, 0.0),
)


def test_a_wall_through_the_rest_pose_is_drawn_again(robots, patterns):
    """The planner refuses such a scene up front; the suite's screen never keeps one."""
    ur5 = robots["ur5"]
    err = rest_collision(ur5, WALL_IN_REST)
    assert err is not None and "the rest pose" in str(err) and "wrist_3_link" in str(err)
    with pytest.raises(PlanningError) as exc:
        plan_pattern(
            patterns["lint_roller"], WALL_IN_REST, PlanOptions(tool="lint_roller", robot="ur5")
        )
    assert str(exc.value) == str(err)
    assert rest_collision(ur5, draw_surface(ur5, "level", np.random.default_rng(0))) is None
    rng = np.random.default_rng([SUITE_SEED, 161])
    kept = reachable_surface(ur5, get_tool("lint_roller"), "vertical", rng)
    assert kept is not None and kept != WALL_IN_REST and rest_collision(ur5, kept) is None


#: The surface the 5 cm screen alone kept for case 36 (PR2, level, duster): its contact
#: points 1 cm inside the far edge are out of reach (2 cm map), and the plan ended in
#: UnreachableWaypoint there.
EDGE_OUT_OF_REACH = Surface(
    (0.25946487436189003, 0.18141177044268034),
    (0.5077934739820504, -0.4694761186593809, 0.6008586816726439),
    0.2903379763683042,
)


def test_the_screen_keeps_no_draw_the_default_reach_map_flags(robots):
    pr2, duster = robots["pr2"], get_tool("duster")
    coarse = ReachParams(resolution=SCREEN_RESOLUTION)
    assert reach_map(pr2, duster, EDGE_OUT_OF_REACH, coarse).fraction == 1.0
    assert reach_map(pr2, duster, EDGE_OUT_OF_REACH, ReachParams()).fraction < 1.0
    kept = reachable_surface(pr2, duster, "level", np.random.default_rng([SUITE_SEED, 36]))
    assert kept is not None and kept != EDGE_OUT_OF_REACH
    assert reach_map(pr2, duster, kept, ReachParams()).fraction == 1.0


def test_the_last_retimings_only_slow_down(patterns, robots, tmp_path):
    """Case 238 (Panda, tilted surface, scrubber): one stroke piece alternated widenings
    of its ramps with slow-downs up to its last re-timing, a widening moved the worst jerk
    elsewhere and higher (1.024x -> 1.038x), and the piece ended at 1.002x the jerk limit
    (TimingInfeasible). The last ``UNIFORM_RESERVE`` re-timings now only slow down."""
    out = run_case(238, patterns, robots, tmp_path)
    assert out.outcome == "passed", out.message


def test_a_slow_arm_is_told_the_tracking_speed_that_plans_it(tmp_path):
    """The bundled Panda at a tenth of its velocity limits (``velocity_scale: 0.1``): the
    tracking's per-step velocity bound (the tool at ``ik.reference_speed`` between
    waypoints) refused it, and the message said "at its limit" with advice to map the
    reach (100 % in reach). It now names the velocity bound and the speed to set, and
    that speed plans."""
    import dataclasses
    import re
    from importlib import resources

    from conftest import ROBOT_SURFACES, sample_pattern
    from planner.errors import UnreachableWaypoint
    from planner.ik import IKParams
    from planner.pipeline import PlanOptions, plan_pattern

    text = (resources.files("planner.robots") / "panda.yaml").read_text()
    robot = tmp_path / "slow-panda.yaml"
    robot.write_text(text.replace("velocity_scale: 1.0", "velocity_scale: 0.1"))
    pattern, surface = sample_pattern("sweeper"), ROBOT_SURFACES["panda"]
    with pytest.raises(UnreachableWaypoint) as info:
        plan_pattern(pattern, surface, PlanOptions(robot=str(robot)))
    assert info.value.bound == "velocity" and "at its velocity bound" in str(info.value)
    speed = float(re.search(r"ik.reference_speed=([0-9.e-]+) or less", str(info.value))[1])
    assert 0 < speed < IKParams().reference_speed
    ik = dataclasses.replace(IKParams(), reference_speed=speed)
    plan = plan_pattern(pattern, surface, PlanOptions(robot=str(robot), ik=ik))
    assert plan.coverage >= 0.97


@pytest.mark.parametrize("tool", ["sweeper", "sponge"])
def test_an_arm_described_by_its_urdf_and_srdf_alone_plans_and_checks(tool, tmp_path):
    """examples/xarm7-robot.yaml: the UFACTORY xArm7, not bundled, from example-robot-
    data's URDF and SRDF and a robot file written from docs/formats.md (by a reviewer
    who had not seen the code's robots)."""
    from importlib import resources

    from conftest import sample_pattern
    from extraction import Surface
    from planner.check import check_plan
    from planner.pipeline import PlanOptions, plan_pattern, write_plan

    robot = str(resources.files("planner.examples") / "xarm7-robot.yaml")
    surface = Surface((0.2, 0.2), (0.35, -0.10, 0.0))
    plan = plan_pattern(sample_pattern(tool), surface, PlanOptions(robot=robot))
    write_plan(plan, tmp_path / "plan.json")
    report = check_plan(tmp_path / "plan.json", robot=robot)
    assert report.passed, report.table()
    assert plan.coverage >= 0.97


def test_a_rest_pose_with_the_tool_under_the_surface_is_named_before_any_tracking():
    """The PR2's sponge 10 cm under a surface over it at rest: the first transition was
    refused at its first sample, "transition leg 0 dips 0.1000 m below the surface ...;
    add a higher via point", which a user cannot do (found by a review on other arms)."""
    from conftest import sample_pattern
    from extraction import Surface
    from planner.errors import CollisionUnavoidable
    from planner.pipeline import PlanOptions, get_robot, plan_pattern
    from planner.tools import choose_tool

    robot = get_robot("pr2")
    pattern = sample_pattern("sponge")
    tip = robot.fk_positions(robot.rest[None, :], choose_tool(pattern, None).offset)[0]
    surface = Surface((0.2, 0.2), (tip[0] - 0.1, tip[1] - 0.1, tip[2] + 0.1))
    said: list[str] = []
    with pytest.raises(CollisionUnavoidable) as info:
        plan_pattern(pattern, surface, PlanOptions(), said.append)
    assert info.value.where == "the rest pose" and info.value.links == ("tool", "table")
    assert "contact point is 100.0 mm below the surface there" in str(info.value)
    assert info.value.exit_code == 4 and not said  # nothing tracked


@pytest.fixture(scope="module")
def xarm_without_margin(tmp_path_factory):
    """examples/xarm7-robot.yaml without ``limits.position_margin`` (its default, 0), and a
    surface on which the IK holds joint2 at its limit: the timed spline between two
    waypoints passed it by 0.2-0.5 mrad, and ``plan`` wrote a plan the check refused
    (found by a review writing robot files for arms cleanplan does not bundle)."""
    from importlib import resources

    from extraction import Surface

    text = (resources.files("planner.examples") / "xarm7-robot.yaml").read_text()
    assert "  position_margin: 0.02" in text
    robot = tmp_path_factory.mktemp("xarm") / "xarm7.yaml"
    robot.write_text(text.replace("  position_margin: 0.02", ""))
    return str(robot), Surface((0.25, 0.2), (0.34, -0.05, 0.0))


def test_a_plan_past_a_position_limit_between_waypoints_is_planned_again_inside(
    xarm_without_margin, tmp_path
):
    from conftest import sample_pattern
    from planner.check import check_plan
    from planner.pipeline import PlanOptions, plan_pattern, position_excess, write_plan

    robot, surface = xarm_without_margin
    said: list[str] = []
    plan = plan_pattern(sample_pattern("sponge"), surface, PlanOptions(robot=robot), said.append)
    rounds = [m for m in said if m.startswith("position: ")]
    assert rounds and rounds[0].startswith("position: joint2 "), said
    excess = position_excess(plan.trajectory, plan.robot)
    assert excess[0] <= 0.0
    # the check's resampling of every interval agrees (the gate skips, by their
    # coefficients' bound, the intervals that cannot reach a limit)
    import numpy as np

    from planner.checks.resample import position_excess_between

    traj, robot_model = plan.trajectory, plan.robot
    full = position_excess_between(
        traj, np.ones(len(traj), bool), robot_model.lower, robot_model.upper, 1000.0
    )[0]
    at_samples = np.max(
        np.fmax(robot_model.lower - traj.positions, traj.positions - robot_model.upper)
    )
    assert max(full, at_samples) <= 0.0 and excess[0] >= at_samples
    write_plan(plan, tmp_path / "plan.json")
    report = check_plan(tmp_path / "plan.json", robot=robot)
    assert report.passed, report.table()


def test_position_limit_exceeded_when_the_rounds_run_out(xarm_without_margin, monkeypatch):
    from conftest import sample_pattern
    from planner import PositionLimitExceeded, pipeline
    from planner.pipeline import PlanOptions, plan_pattern

    monkeypatch.setattr(pipeline, "POSITION_ROUNDS", 0)
    robot, surface = xarm_without_margin
    with pytest.raises(PositionLimitExceeded) as info:
        plan_pattern(sample_pattern("sponge"), surface, PlanOptions(robot=robot))
    err = info.value
    assert err.exit_code == 4 and err.joint == "joint2" and err.margin == 0.0
    assert 0.0 < err.excess < 1e-3 and "limits.position_margin" in str(err)


def test_position_excess_reads_samples_and_between_them():
    """At a sample, and on the quintic between two samples whose positions are inside
    (a velocity carries it past the limit), continuous joints unbounded."""
    import numpy as np

    from planner.pipeline import get_robot, position_excess
    from planner.trajectory import JointTrajectory

    robot = get_robot("panda")
    n = len(robot.joint_names)
    t = np.array([0.0, 0.01])
    q = np.tile((robot.lower + robot.upper) / 2, (2, 1))
    q[:, 3] = robot.upper[3] - 1e-4
    v = np.zeros((2, n))
    v[0, 3] = 0.5  # 0.5 rad/s toward the limit, 0 at the next sample
    traj = JointTrajectory(robot.joint_names, t, q, v, np.zeros((2, n)), np.zeros(2, bool))
    excess, joint, at = position_excess(traj, robot)
    assert joint == robot.joint_names[3] and 0.0 < excess < 0.5 * 0.01 and 0 < at < 0.01
    q[1, 3] = robot.upper[3] + 2e-3
    traj = JointTrajectory(robot.joint_names, t, q, 0 * v, np.zeros((2, n)), np.zeros(2, bool))
    assert position_excess(traj, robot)[0] == pytest.approx(2e-3)


def test_the_advised_tracking_speed_is_rounded_down():
    """Rounded to nearest, 1.4x the bound advised 0.2 m/s, which still asks 1.12x of it."""
    import re

    import numpy as np

    from planner.ik.tracking import _slower_tracking

    for ratio in np.geomspace(1.001, 500.0, 2000):
        advice = _slower_tracking(0.25, float(ratio))
        speed = float(re.search(r"ik.reference_speed=([0-9.e-]+) or less", advice)[1])
        assert 0 < speed and ratio * speed / 0.25 <= 0.9 + 1e-12, (ratio, speed)
        assert ratio * speed / 0.25 > 0.09, (ratio, speed)  # one digit: within 10x of it


def test_a_rewritten_robot_file_is_read_again(tmp_path, monkeypatch):
    """get_robot keeps a model per (file, torso, base) and reads it again when the robot
    YAML changed (a limits sweep from Python) or a relative path names another file (before:
    the first model was reused by its path string, and the plan had the old limits)."""
    from importlib import resources

    from planner.pipeline import get_robot

    text = (resources.files("planner.robots") / "pr2.yaml").read_text()
    robot = tmp_path / "r.yaml"
    robot.write_text(text)
    first = get_robot(robot)
    assert get_robot(robot) is first
    robot.write_text(text.replace("velocity_scale: 1.0", "velocity_scale: 0.3"))
    again = get_robot(robot)
    assert again is not first
    np.testing.assert_allclose(again.velocity, 0.3 * first.velocity)
    # the same relative name in another folder is another file
    other = tmp_path / "other"
    other.mkdir()
    (other / "r.yaml").write_text(text)
    monkeypatch.chdir(tmp_path)
    here = get_robot("r.yaml")
    monkeypatch.chdir(other)
    there = get_robot("r.yaml")
    assert there is not here
    np.testing.assert_allclose(there.velocity, first.velocity)
    np.testing.assert_allclose(here.velocity, again.velocity)


def test_a_wider_margin_that_leaves_a_waypoint_out_of_reach_is_said(tmp_path):
    """The Panda at position_margin 0 on a surface where the round's wider margin leaves a
    waypoint unreachable: the first round's message was re-raised, saying nothing of the
    round (found by a re-review)."""
    from importlib import resources

    from conftest import sample_pattern
    from extraction import Surface
    from planner import PositionLimitExceeded
    from planner.pipeline import PlanOptions, plan_pattern

    text = (resources.files("planner.robots") / "panda.yaml").read_text()
    robot = tmp_path / "panda0.yaml"
    robot.write_text(text.replace("position_margin: 0.02", "position_margin: 0"))
    surface = Surface((0.35, 0.3), (0.35, -0.05, 0.0))
    with pytest.raises(PositionLimitExceeded) as info:
        plan_pattern(sample_pattern("sponge"), surface, PlanOptions(robot=str(robot)))
    message = str(info.value)
    assert "leaves waypoint" in message and "out of reach" in message
    assert "set a wider limits.position_margin" not in message and info.value.margin == 0.0
