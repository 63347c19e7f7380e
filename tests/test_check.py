"""Tests of planner.check: plans built here from real PR2 forward kinematics, then corrupted
one way at a time; each corruption must fail exactly the check that guards against it.

The test oracle (forward kinematics, IK of the start configuration, min-jerk motions) is
written here with Pinocchio directly, independently of planner.checks.
"""

from __future__ import annotations

import copy
import functools
import importlib.metadata
import json
import math
from importlib import resources
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml
from scipy.optimize import least_squares

from planner.check import CheckReport, CheckTolerances, FiniteDifferenceTolerance, check_plan
from planner.checks.replay import resolve_urdf
from planner.checks.replay import soft_limits as urdf_soft_limits
from planner.checks.resample import evaluate, quintic_coefficients, resample_times
from planner.errors import InvalidConfig

URDF = "example-robot-data:pr2_description/urdf/pr2.urdf"
ARM = [
    "r_shoulder_pan_joint",
    "r_shoulder_lift_joint",
    "r_upper_arm_roll_joint",
    "r_elbow_flex_joint",
    "r_forearm_roll_joint",
    "r_wrist_flex_joint",
    "r_wrist_roll_joint",
]
TORSO = 0.15
#: The held joints of robots/pr2.yaml (the torso and the left arm held at its side).
FIXED = {
    **yaml.safe_load((Path(__file__).resolve().parents[1] / "robots" / "pr2.yaml").read_text())[
        "fixed_joints"
    ],
    "torso_lift_joint": TORSO,
}
#: These hand-made plans cover an arc, not a surface: coverage is not what they test.
TOL = CheckTolerances(coverage_min=0.0)
#: The checks a plan that never touches the surface fails.
NO_CONTACT = {"contact_distance", "contact_tilt", "contact_inside"}
BASE_POSE = [0.2, -0.1, 0.3]
SPONGE_OFFSET = [0.12, 0.0, 0.0, 0.0, -0.7071068, 0.0, 0.7071068]
WIDTH = 0.09
URDF_VELOCITY = [2.088, 2.082, 3.27, 3.3, 3.6, 3.078, 3.6]
ACCELERATION = [1.5, 1.5, 2.0, 2.0, 3.0, 3.0, 3.0]
JERK = [15.0, 15.0, 20.0, 20.0, 30.0, 30.0, 30.0]
PERIOD = 0.01
#: Margin of the test surface around the contact arc [m].
SURFACE_MARGIN = 0.03
#: Duration of the free-space test motion [s]: within the acceleration limits.
FREE_DURATION = 3.0


@functools.cache
def model() -> pin.Model:
    dist = importlib.metadata.distribution("example-robot-data")
    file = next(f for f in dist.files if f.as_posix().endswith("pr2_description/urdf/pr2.urdf"))
    return pin.buildModelFromUrdf(str(dist.locate_file(file)))


def quat_normalized(offset):
    o = np.asarray(offset, dtype=float).copy()
    o[3:] /= np.linalg.norm(o[3:])
    return o


def contact_pose(angles, offset=SPONGE_OFFSET, base_pose=BASE_POSE, torso=TORSO) -> pin.SE3:
    """Oracle: the contact frame in the world for arm angles, shape (7,) [rad]."""
    m = model()
    data = m.createData()
    q = pin.neutral(m)
    q[m.joints[m.getJointId("torso_lift_joint")].idx_q] = torso
    for name, a in zip(ARM, angles, strict=True):
        j = m.joints[m.getJointId(name)]
        if j.nq == 2:
            q[j.idx_q : j.idx_q + 2] = math.cos(a), math.sin(a)
        else:
            q[j.idx_q] = a
    pin.framesForwardKinematics(m, data, q)
    x, y, yaw = base_pose
    world_base = pin.SE3(pin.rpy.rpyToMatrix(0, 0, yaw), np.array([x, y, 0.0]))
    base = data.oMf[m.getFrameId("base_link")]
    tool = data.oMf[m.getFrameId("r_gripper_tool_frame")]
    return world_base * base.inverse() * tool * pin.XYZQUATToSE3(quat_normalized(offset))


@functools.cache
def start_configuration() -> tuple[float, ...]:
    """Arm angles with the sponge's contact z straight up at (0.6, -0.2, 0.65) in base_link."""
    target = np.array([0.6, -0.2, 0.65])
    seed = np.array([-0.5, 0.3, -1.4, -1.6, 0.0, -1.1])
    # inside the URDF's safety-controller soft limits, which the robot file holds
    soft = urdf_soft_limits(resolve_urdf(URDF, Path("."), "test"))
    lo = [soft[n][0] if n in soft else -np.inf for n in ARM[:6]]  # forearm roll: continuous
    hi = [soft[n][1] if n in soft else np.inf for n in ARM[:6]]

    def residual(a, reg):
        pose = contact_pose([*a, 0.0], base_pose=[0, 0, 0])
        return np.r_[pose.rotation[:, 2] - [0, 0, 1], pose.translation - target, reg * (a - seed)]

    rough = least_squares(residual, seed, bounds=(lo, hi), args=(0.01,))
    exact = least_squares(
        residual, rough.x, bounds=(lo, hi), args=(0.0,), xtol=1e-15, ftol=1e-15, gtol=1e-15
    )
    assert np.abs(residual(exact.x, 0.0)).max() < 1e-12
    return tuple(exact.x)


def min_jerk(q0, q1, duration, t):
    """Min-jerk (quintic) motion: positions, velocities, accelerations, each (N, n)."""
    q0, q1 = np.asarray(q0, float), np.asarray(q1, float)
    s = np.clip(np.asarray(t, float) / duration, 0, 1)[:, None]
    d = (q1 - q0)[None, :]
    pos = q0 + d * (10 * s**3 - 15 * s**4 + 6 * s**5)
    vel = d * (30 * s**2 - 60 * s**3 + 30 * s**4) / duration
    acc = d * (60 * s - 180 * s**2 + 120 * s**3) / duration**2
    return pos, vel, acc


def make_plan(
    q0,
    q1,
    duration,
    *,
    contact=True,
    times=None,
    surface=None,
    velocity=None,
    acceleration=None,
    jerk=None,
) -> dict:
    """A plan dict of a min-jerk motion q0 -> q1 sampled at PERIOD (or at ``times``)."""
    t = np.arange(round(duration / PERIOD) + 1) * PERIOD if times is None else np.asarray(times)
    pos, vel, acc = min_jerk(q0, q1, duration, t)
    flags = np.broadcast_to(np.asarray(contact, bool), t.shape)
    plan = {
        "format": "cleanplan.joint_trajectory/1",
        "joint_names": list(ARM),
        "points": [
            {
                "time_from_start": float(t[i]),
                "positions": pos[i].tolist(),
                "velocities": vel[i].tolist(),
                "accelerations": acc[i].tolist(),
                "contact": bool(flags[i]),
            }
            for i in range(t.size)
        ],
        "robot": {
            "name": "pr2",
            "urdf": URDF,
            "srdf": "example-robot-data:pr2_description/srdf/pr2.srdf",
            "base_frame": "base_link",
            "base_pose": list(BASE_POSE),
            "fixed_joints": dict(FIXED),
        },
        "tool": {
            "name": "sponge",
            "frame": "r_gripper_tool_frame",
            "offset": list(SPONGE_OFFSET),
            "width": WIDTH,
        },
        "surface": surface,
        "limits": {
            "velocity": list(velocity or URDF_VELOCITY),
            "acceleration": list(acceleration or ACCELERATION),
            "jerk": list(jerk or JERK),
        },
        "report": {"duration": float(t[-1]), "coverage": 0.0, "timings": {}},
    }
    if surface is None:
        plan["surface"] = surface_around(plan)
    return plan


def contact_points(plan) -> np.ndarray:
    """Oracle: contact points in the world of every sample, shape (N, 3) [m]."""
    return np.array(
        [
            contact_pose(
                p["positions"],
                plan["tool"]["offset"],
                plan["robot"]["base_pose"],
                plan["robot"]["fixed_joints"]["torso_lift_joint"],
            ).translation
            for p in plan["points"]
        ]
    )


SURFACE_YAW = 0.3


def surface_frame(yaw=SURFACE_YAW):
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def surface_around(plan, margin=SURFACE_MARGIN) -> dict:
    """A horizontal surface (yaw SURFACE_YAW) through the first contact point, around them all."""
    pts = contact_points(plan)
    rot = surface_frame()
    local = pts @ rot  # rotation about z: the plane height is unchanged
    lo, hi = local.min(axis=0) - margin, local.max(axis=0) + margin
    origin = rot @ np.array([lo[0], lo[1], local[0, 2]])
    return {
        "size": [float(hi[0] - lo[0]), float(hi[1] - lo[1])],
        "origin": origin.tolist(),
        "yaw": SURFACE_YAW,
    }


def start_contact_plan() -> tuple[list[float], list[float]]:
    q0 = list(start_configuration()) + [3.0]  # wrist roll beyond pi: unwrapped
    q1 = list(q0)
    q1[0] += 0.25  # shoulder pan: the contact point sweeps an arc at constant height
    q1[6] = 3.6  # wrist roll about the contact z axis: point and tilt unchanged
    return q0, q1


@functools.cache
def _contact_plan_json() -> str:
    q0, q1 = start_contact_plan()
    return json.dumps(make_plan(q0, q1, 1.2))


@pytest.fixture
def contact_plan() -> dict:
    """Sponge on the surface all along: an arc swept by the shoulder pan in 1.2 s, 121 samples."""
    return json.loads(_contact_plan_json())


@functools.cache
def _free_plan_json() -> str:
    q0 = list(start_configuration()) + [0.0]
    q1 = list(q0)
    q1[3] = -0.16  # elbow close to its upper soft limit -0.15 (<limit>: 0)
    q1[4] = q0[4] - 2.5  # forearm roll crosses -pi: unwrapped
    q1[6] = 4.0  # wrist roll beyond pi
    plan = make_plan(
        q0,
        q1,
        FREE_DURATION,
        contact=False,
        surface={"size": [1.0, 1.0], "origin": [0.0, -0.5, -0.5], "yaw": 0.0},
    )
    return json.dumps(plan)


@pytest.fixture
def free_plan() -> dict:
    """A free-space move of three joints in 3 s, no contact, the surface far below."""
    return json.loads(_free_plan_json())


def robot_with(folder, **limits) -> str:
    """A copy of robots/pr2.yaml in ``folder`` with ``limits`` keys replaced (its path)."""
    data = yaml.safe_load((resources.files("planner.robots") / "pr2.yaml").read_text())
    data["limits"].update({k: list(v) for k, v in limits.items()})
    path = folder / "pr2-test.yaml"
    path.write_text(yaml.safe_dump(data))
    return str(path)


def check(plan, tol: CheckTolerances | None = None, robot: str | None = None) -> CheckReport:
    """check_plan with TOL; for a plan that never touches the surface, the NO_CONTACT rows
    must fail and are left out."""
    report = check_plan(plan, TOL if tol is None else tol, robot=robot)
    data = plan if isinstance(plan, dict) else json.loads(plan.read_text())
    trajectories = [s["trajectory"] for s in data.get("segments", [])] or [data]
    if not any(p["contact"] for t in trajectories for p in t["points"]):
        assert NO_CONTACT <= set(report.failed)
        report = CheckReport([it for it in report.items if it.name not in NO_CONTACT])
    return report


def failures(plan, tol: CheckTolerances | None = None, robot: str | None = None) -> set[str]:
    return set(check(plan, tol, robot).failed)


# ---- plans that pass -------------------------------------------------------------------------


def test_contact_plan_passes(contact_plan):
    report = check(contact_plan)
    assert report.passed, report.table()
    assert report["contact_distance"].value < 1e-9
    assert report["contact_tilt"].value < 1e-6
    assert report["position_limits"].value < 0


def test_free_plan_with_continuous_joints_beyond_pi_passes(free_plan):
    positions = np.array([p["positions"] for p in free_plan["points"]])
    assert positions[:, 4].min() < -math.pi and positions[:, 6].max() > math.pi
    report = check(free_plan)
    assert report.passed, report.table()
    assert "r_forearm_roll_joint" in report["position_limits"].detail  # named as not bounded


def test_file_input_and_table_and_dict(contact_plan, tmp_path):
    path = tmp_path / "plan.json"
    path.write_text(json.dumps(contact_plan))
    report = check(path)
    assert report.passed
    table = report.table()
    assert table.splitlines()[0].split()[:5] == ["check", "value", "limit", "unit", "result"]
    checks = sum(it.state != "info" for it in report.items)
    assert f"PASSED: all {checks} checks" in table.splitlines()[-1]
    out = report.to_dict()
    json.dumps(out, allow_nan=False)
    assert out["passed"] and {i["name"] for i in out["items"]} >= {"finite", "coverage"}


def test_plan_rounded_to_9_decimals_passes(contact_plan):
    """planner.trajectory writes floats rounded to 9 decimals: within position_resolution."""

    def rounded(x):
        if isinstance(x, dict):
            return {k: rounded(v) for k, v in x.items()}
        if isinstance(x, list):
            return [rounded(v) for v in x]
        return round(x, 9) if isinstance(x, float) else x

    assert check(rounded(contact_plan)).passed


def test_short_plans_fail_without_crashing(contact_plan):
    contact_plan["points"] = contact_plan["points"][:1]
    assert {"time_increasing", "fd_velocity"} <= set(check(contact_plan).failed)


# ---- one corruption at a time ----------------------------------------------------------------


def test_position_beyond_urdf_limit_fails(free_plan):
    q0 = free_plan["points"][0]["positions"]
    q1 = list(free_plan["points"][-1]["positions"])
    q1[3] = 0.01  # elbow flex upper limit is 0
    plan = make_plan(q0, q1, FREE_DURATION, contact=False, surface=free_plan["surface"])
    report = check(plan)
    assert set(report.failed) == {"position_limits", "soft_limits"}  # soft upper: -0.15
    assert report["position_limits"].value == pytest.approx(0.01, abs=1e-9)
    assert report["soft_limits"].value == pytest.approx(0.16, abs=1e-9)
    assert "r_elbow_flex_joint" in report["position_limits"].detail


def test_held_joint_beyond_urdf_limit_fails(contact_plan):
    contact_plan["robot"]["fixed_joints"]["torso_lift_joint"] = 0.32  # travel 0..0.31 m
    contact_plan["surface"] = surface_around(contact_plan)  # the arm rose with the torso
    report = check(contact_plan)
    assert set(report.failed) == {"position_limits", "soft_limits"}  # soft upper: 0.305 m
    assert "torso_lift_joint" in report["position_limits"].detail
    assert "held joint torso_lift_joint" in report["soft_limits"].detail


def test_velocity_spike_at_a_sample_fails(contact_plan):
    contact_plan["points"][60]["velocities"][0] = 2.2  # URDF limit 2.088
    report = check(contact_plan)
    # a spike that the positions do not show is also a finite-difference mismatch and
    # makes the reconstruction overshoot in velocity and acceleration
    assert set(report.failed) == {
        "velocity_samples",
        "velocity_resampled",
        "acceleration_resampled",
        "fd_velocity",
    }
    assert report["velocity_samples"].sample == 60


def test_velocity_limit_edge_at_samples(contact_plan, tmp_path):
    """The velocity limit is the robot file's (limits.velocity tightens the URDF's)."""
    peak = max(abs(p["velocities"][0]) for p in contact_plan["points"])
    velocity = list(URDF_VELOCITY)
    velocity[0] = peak / 1.0005  # over at the samples by 0.05 %
    contact_plan["limits"]["velocity"] = velocity
    report = check(contact_plan, robot=robot_with(tmp_path, velocity=velocity))
    assert set(report.failed) == {"velocity_samples"}  # the 1 kHz check allows 0.1 %
    velocity[0] = peak / 1.002
    contact_plan["limits"]["velocity"] = velocity
    robot = robot_with(tmp_path / "..", velocity=velocity)
    assert failures(contact_plan, robot=robot) == {"velocity_samples", "velocity_resampled"}


def test_velocity_over_limit_only_between_samples_fails(tmp_path):
    q0, _ = start_contact_plan()
    q1 = list(q0)
    q1[0] += 0.05
    duration = 0.21  # 22 samples: the velocity peak at 0.105 s falls between two samples
    fast = {"acceleration": [10.0] * 7, "jerk": [400.0] * 7}
    plan = make_plan(q0, q1, duration, **fast)
    assert check(plan, robot=robot_with(tmp_path, **fast)).passed
    peak = 1.875 * 0.05 / duration  # min-jerk peak velocity
    sampled = max(abs(p["velocities"][0]) for p in plan["points"])
    assert sampled < peak / 1.004
    velocity = list(URDF_VELOCITY)
    velocity[0] = peak / 1.002
    robot = robot_with(tmp_path, velocity=velocity, **fast)
    report = check(make_plan(q0, q1, duration, velocity=velocity, **fast), robot=robot)
    assert set(report.failed) == {"velocity_resampled"}
    assert report["velocity_resampled"].value == pytest.approx(1.002, rel=1e-6)
    assert report["velocity_samples"].value < 1.0


def test_velocities_inconsistent_with_positions_fail(contact_plan):
    for p in contact_plan["points"]:
        p["velocities"][0] *= 1.003  # 0.3 %: 1.2 mrad/s at the peak, > the 0.9 mrad/s allowed
    assert failures(contact_plan) == {"fd_velocity"}


def test_finite_difference_tolerance_edge(contact_plan):
    tol = CheckTolerances(fd_velocity=FiniteDifferenceTolerance(relative=0.0, jerk_factor=1.0))
    i, h = 60, PERIOD
    allowed = JERK[0] * h * h / 6 + tol.position_resolution / h  # interior, uniform spacing
    positions = [p["positions"][0] for p in contact_plan["points"]]
    central = (positions[i + 1] - positions[i - 1]) / (2 * h)
    for factor, fails in ((0.8, False), (1.2, True)):
        plan = copy.deepcopy(contact_plan)
        plan["points"][i]["velocities"][0] = central + factor * allowed
        assert ("fd_velocity" in failures(plan, tol)) is fails


def test_contact_off_the_plane_fails_at_1mm_passes_at_04mm(contact_plan):
    for dz, expected in ((0.001, {"contact_distance"}), (0.0004, set())):
        plan = copy.deepcopy(contact_plan)
        plan["surface"]["origin"][2] += dz
        assert failures(plan) == expected


def tilted_offset(angle):
    """The sponge offset rotated by ``angle`` about its contact frame's x axis."""
    o = quat_normalized(SPONGE_OFFSET)
    rotated = pin.XYZQUATToSE3(o) * pin.SE3(pin.rpy.rpyToMatrix(angle, 0, 0), np.zeros(3))
    return pin.SE3ToXYZQUAT(rotated).tolist()


def test_tilt_fails_at_1_1_deg_passes_at_0_9_deg(contact_plan):
    """A tilted offset is not tools.yaml's sponge (tool_match); the replay's tilt is
    measured all the same."""
    for degrees, expected in ((1.1, {"contact_tilt"}), (0.9, set())):
        plan = copy.deepcopy(contact_plan)
        plan["tool"]["offset"] = tilted_offset(math.radians(degrees))
        report = check(plan)
        assert set(report.failed) == expected | {"tool_match"}
        assert report["contact_tilt"].value == pytest.approx(math.radians(degrees), abs=1e-6)


def test_contact_point_outside_rectangle_fails(contact_plan):
    local = contact_points(contact_plan) @ surface_frame()
    reach = local[:, 0].max() - (np.asarray(contact_plan["surface"]["origin"]) @ surface_frame())[0]
    for out, expected in ((0.001, {"contact_inside"}), (0.0004, set())):
        plan = copy.deepcopy(contact_plan)
        plan["surface"]["size"][0] = float(reach - out)
        report = check(plan)
        assert set(report.failed) == expected
        assert report["contact_inside"].value == pytest.approx(out, abs=1e-9)


def test_transfer_below_the_surface_fails(free_plan):
    pts = contact_points(free_plan)
    i = int(np.argmin(pts[:, 2]))
    for dz, expected in ((0.001, {"transfer_above"}), (0.0004, set()), (-0.01, set())):
        plan = copy.deepcopy(free_plan)
        plan["surface"] = {
            "size": [0.4, 0.4],
            "yaw": 0.0,
            "origin": [pts[i, 0] - 0.2, pts[i, 1] - 0.2, pts[i, 2] + dz],
        }
        report = check(plan)
        assert set(report.failed) == expected
        assert report["transfer_above"].value == pytest.approx(dz, abs=1e-9)


def test_transfer_outside_the_footprint_is_ignored(free_plan):
    pts = contact_points(free_plan)
    i = int(np.argmin(pts[:, 2]))
    far = pts[:, 0].max() + WIDTH / 2 + 0.01  # the whole motion lies beyond the grown rectangle
    free_plan["surface"] = {"size": [0.4, 0.4], "yaw": 0.0, "origin": [far, pts[i, 1], 2.0]}
    report = check(free_plan)
    assert report.passed and "no non-contact sample" in report["transfer_above"].detail


def test_nan_is_a_failed_check_not_a_crash(contact_plan, tmp_path):
    contact_plan["points"][60]["positions"][2] = float("nan")
    report = check(contact_plan)
    assert set(report.failed) == {"finite"}
    assert report["finite"].sample == 60 and "r_upper_arm_roll_joint" in report["finite"].detail
    path = tmp_path / "nan.json"
    path.write_text(json.dumps(contact_plan))  # writes the NaN literal
    assert set(check(path).failed) == {"finite"}


def test_nan_in_header_fails_every_dependent_check(contact_plan):
    contact_plan["surface"]["yaw"] = float("nan")
    report = check(contact_plan)
    assert "finite" in report.failed and "contact_distance" in report.failed
    assert "time_increasing" not in report.failed
    json.dumps(report.to_dict(), allow_nan=False)


def test_non_fixed_period_fails():
    q0, q1 = start_contact_plan()
    t = np.arange(121) * PERIOD
    t[40] += 0.002  # positions, velocities, accelerations stay exact at the shifted time
    plan = make_plan(q0, q1, 1.2, times=t)
    report = check(plan)
    assert set(report.failed) == {"fixed_period"}
    assert report["fixed_period"].value == pytest.approx(0.002, abs=1e-9)


def test_time_not_increasing_fails(contact_plan):
    contact_plan["points"][50]["time_from_start"] = contact_plan["points"][49]["time_from_start"]
    report = check(contact_plan)
    assert {"time_increasing", "fixed_period"} <= set(report.failed)


def test_plan_velocity_limit_above_urdf_fails(contact_plan):
    contact_plan["limits"]["velocity"][0] = 1.1 * URDF_VELOCITY[0]
    report = check(contact_plan)
    assert set(report.failed) == {"plan_limits"}
    assert report["plan_limits"].value == pytest.approx(1.1, rel=1e-3)


# ---- coverage --------------------------------------------------------------------------------


def test_coverage_of_an_arc_matches_the_annulus_sector(contact_plan):
    contact_plan["surface"] = surface_around(contact_plan, margin=WIDTH)  # whole disc inside
    pts = contact_points(contact_plan)
    # the arc's centre: the shoulder pan axis (vertical) through the circle's points
    a, b, c = pts[0, :2], pts[60, :2], pts[-1, :2]
    ax, ay = np.linalg.solve(2 * np.array([b - a, c - a]), [b @ b - a @ a, c @ c - a @ a])
    radius = float(np.linalg.norm(a - [ax, ay]))
    area = 0.25 * radius * WIDTH + math.pi * WIDTH**2 / 4  # sector of the annulus + two caps
    size = contact_plan["surface"]["size"]
    report = check(contact_plan)
    assert report["coverage"].value * size[0] * size[1] == pytest.approx(area, rel=0.02)
    tol = CheckTolerances(coverage_min=report["coverage"].value + 0.01)
    assert failures(contact_plan, tol) == {"coverage"}


def test_multi_segment_plan(contact_plan):
    second = copy.deepcopy(contact_plan)
    second["points"][10]["positions"][0] = float("nan")
    segments = [
        {"base_pose": list(BASE_POSE), "trajectory": contact_plan},
        {"base_pose": list(BASE_POSE), "trajectory": second},
    ]
    for s in segments:
        del s["trajectory"]["robot"]["base_pose"]
    report = check({"format": "cleanplan.multi_plan/1", "segments": segments})
    assert set(report.failed) == {"s1.finite"}
    assert report["coverage"].value >= report["s0.coverage"].value > 0
    segments[1]["trajectory"]["robot"]["base_pose"] = [0.0, 0.0, 0.0]
    with pytest.raises(InvalidConfig) as err:
        check({"format": "cleanplan.multi_plan/1", "segments": segments})
    assert err.value.field == "segments[1].base_pose"


# ---- malformed plans -------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("corrupt", "field"),
    [
        (lambda p: p.pop("surface"), "surface"),
        (lambda p: p["points"][3]["positions"].pop(), "points[3].positions"),
        (lambda p: p["points"][3].pop("contact"), "points[3].contact"),
        (lambda p: p["points"][3].__setitem__("contact", 1), "points[3].contact"),
        (lambda p: p["points"][3]["velocities"].__setitem__(2, None), "points[3].velocities[2]"),
        (lambda p: p["limits"]["jerk"].pop(), "limits.jerk"),
        (lambda p: p.__setitem__("format", "cleanplan.joint_trajectory/9"), "format"),
        (lambda p: p["joint_names"].__setitem__(0, "r_nose_joint"), "joint_names"),
        (lambda p: p["tool"].__setitem__("frame", "r_nose_frame"), "tool.frame"),
        (lambda p: p["robot"].__setitem__("urdf", "example-robot-data:nope.urdf"), "robot.urdf"),
        (lambda p: p["tool"]["offset"].__setitem__(6, 0.2), "tool.offset"),
    ],
)
def test_malformed_plan_raises_invalid_config(contact_plan, corrupt, field):
    corrupt(contact_plan)
    with pytest.raises(InvalidConfig) as err:
        check(contact_plan)
    assert err.value.field == field


def test_not_json_raises_invalid_config(tmp_path):
    path = tmp_path / "plan.json"
    path.write_text("{ not json")
    with pytest.raises(InvalidConfig) as err:
        check(path)
    assert err.value.source == str(path)
    with pytest.raises(InvalidConfig):
        check(tmp_path / "missing.json")


# ---- the reconstruction itself ---------------------------------------------------------------


def test_quintic_hermite_reproduces_a_quintic():
    rng = np.random.default_rng(7)
    coeffs = rng.normal(size=(6, 2))
    t = np.array([0.0, 0.013, 0.02, 0.041])

    def poly(k, x):
        return sum(
            coeffs[i] * math.factorial(i) / math.factorial(i - k) * x[:, None] ** (i - k)
            for i in range(k, 6)
        )

    class Samples:  # the attributes planner.checks.resample reads
        time, positions, velocities, accelerations = t, poly(0, t), poly(1, t), poly(2, t)

    c, h = quintic_coefficients(Samples)
    s, interval = resample_times(h, 1000.0)
    vel, acc, jerk = evaluate(c, h, s, interval)
    x = t[interval] + s * h[interval]
    np.testing.assert_allclose(vel, poly(1, x), rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(acc, poly(2, x), rtol=1e-9, atol=1e-7)
    np.testing.assert_allclose(jerk, poly(3, x), rtol=1e-7, atol=1e-5)
    assert interval.size == 13 + 7 + 21 + 1


def test_multi_segment_plan_on_different_surfaces_has_no_union(contact_plan):
    other = copy.deepcopy(contact_plan)
    other["surface"] = surface_around(other, margin=WIDTH)
    plan = {
        "format": "cleanplan.multi_plan/1",
        "segments": [
            {"base_pose": list(BASE_POSE), "trajectory": contact_plan},
            {"base_pose": list(BASE_POSE), "trajectory": other},
        ],
    }
    report = check(plan, CheckTolerances(coverage_min=0.5))
    names = [item.name for item in report.items]
    assert "coverage" not in names and {"s0.coverage", "s1.coverage"} <= set(names)
    assert report["s1.coverage"].value < report["s0.coverage"].value  # a larger surface
    assert set(report.failed) <= {"s0.coverage", "s1.coverage"}


def test_working_direction_is_measured_over_a_baseline_not_two_samples():
    """Regression (a PR2 lint-roller plan on a wall failed by 0.4 deg at 1 cm/s): at
    0.1 mm per sample, 0.05 mm of lateral tracking noise turns a two-sample direction by
    up to ~27 deg; over the 5 mm baseline it stays within a degree."""
    from planner.checks.direction import _baseline_motion

    n = 400
    along = 1e-4 * np.arange(n)  # 0.1 mm per sample: 1 cm/s at 100 Hz
    lateral = 5e-5 * np.random.default_rng(3).choice([-1.0, 1.0], n)
    origin = np.column_stack([along, lateral, np.zeros(n)])
    contact = np.ones(n, dtype=bool)
    rows = np.arange(1, n - 1)
    normal = np.array([0.0, 0.0, 1.0])
    two = origin[rows + 1] - origin[rows - 1]
    assert np.degrees(np.max(np.abs(np.arctan2(two[:, 1], two[:, 0])))) > 10.0
    base = _baseline_motion(contact, origin, normal, rows, CheckTolerances().direction_baseline)
    ok = np.all(np.isfinite(base), axis=1)
    assert 0.7 * rows.size < ok.sum() < rows.size  # the run's 5 mm ends are not judged
    assert np.degrees(np.max(np.abs(np.arctan2(base[ok, 1], base[ok, 0])))) < 1.0


def test_the_table_shows_the_digits_that_tell_a_failing_value_from_its_limit():
    from planner.checks.item import CheckItem

    rows = [
        CheckItem("jerk_transitions", 1.0000000000001998, 1.0, False, unit="x limit"),
        CheckItem("jerk_strokes", 0.99987, 1.001, True, unit="x limit"),
        CheckItem("coverage", 0.97, 0.97, True, relation=">="),
    ]
    lines = CheckReport(rows).table().splitlines()
    assert "1.0000000000001998  <= 1 " in lines[1] and "FAIL" in lines[1]
    assert "0.9999  " in lines[2] and "<= 1.001" in lines[2]  # 4 digits tell them apart
    assert "0.97  " in lines[3] and ">= 0.97" in lines[3]  # equal values: 4 digits


@pytest.mark.parametrize(("velocity", "passes"), [(0.9e-7, True), (1.1e-7, False)])
def test_rest_velocity_at_its_edge(real_plan, velocity, passes):
    """The last sample's velocity is held to rest_velocity (1e-7 rad/s): under the 1.19e-7
    (float epsilon) above which a ros2_controllers JointTrajectoryController refuses a
    trajectory that does not end at rest."""
    assert CheckTolerances().rest_velocity == 1e-7
    real_plan["points"][-1]["velocities"][0] = velocity
    assert check_plan(real_plan, TOL)["rest"].passed is passes


def test_soft_limits_are_held_at_their_edge(real_plan):
    """The URDF's safety-controller soft limits: the PR2's rest pose has its shoulder lift
    at -0.33, 0.0236 rad inside the soft lower limit -0.3536 (the robot file honours them,
    so the row is judged against 0); a sample just past fails, one at it passes."""
    item = check_plan(real_plan, TOL)["soft_limits"]
    assert item.passed and not item.info and item.limit == 0.0
    assert item.value == pytest.approx(-0.3536 - -0.33)  # the closest approach: at rest
    assert "r_shoulder_lift_joint" in item.detail
    k = len(real_plan["points"]) // 2
    for value, passes in ((-0.3536, True), (-0.3536 - 1e-6, False)):
        real_plan["points"][k]["positions"][1] = value
        item = check_plan(real_plan, TOL)["soft_limits"]
        assert item.passed is passes and item.sample == k
        assert not passes or item.value == pytest.approx(0.0, abs=1e-12)
    assert "soft limits [-0.3536, 1.2963]; 1 of" in item.detail


def test_soft_limits_of_a_held_joint(real_plan):
    """A held joint past its soft limits (the PR2's torso below 0.0115 m) fails the row."""
    real_plan["robot"]["fixed_joints"]["torso_lift_joint"] = 0.005
    item = check_plan(real_plan, TOL)["soft_limits"]
    assert not item.passed and item.value == pytest.approx(0.0065)
    assert "held joint torso_lift_joint = 0.005" in item.detail


def test_soft_limits_are_info_when_the_robot_file_does_not_hold_them(real_plan, tmp_path):
    """A robot file with ``limits.soft_limits: false`` makes the row info."""
    data = yaml.safe_load((resources.files("planner.robots") / "pr2.yaml").read_text())
    data["limits"]["soft_limits"] = False
    (tmp_path / "pr2_hard.yaml").write_text(yaml.safe_dump(data))
    real_plan["points"][5]["positions"][1] = -0.4
    item = check_plan(real_plan, TOL, robot=tmp_path / "pr2_hard.yaml")["soft_limits"]
    assert item.info and item.value == pytest.approx(0.0464)
    assert "limits.soft_limits: false" in item.detail
