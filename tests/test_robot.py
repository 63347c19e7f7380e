"""Robot model: loading, validation, conversions and forward kinematics."""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml

from planner.errors import InvalidConfig
from planner.robot import find_urdf, load_robot

PR2_YAML = Path(__file__).resolve().parents[1] / "robots" / "pr2.yaml"
SPONGE = np.array([0.0, 0.0, 0.12, 1.0, 0.0, 0.0, 0.0])


@pytest.fixture(scope="module")
def robot():
    return load_robot()


def _write(tmp_path: Path, edit) -> Path:
    data = yaml.safe_load(PR2_YAML.read_text())
    edit(data)
    out = tmp_path / "robot.yaml"
    out.write_text(yaml.safe_dump(data))
    return out


def test_urdf_found_through_package_metadata():
    path = find_urdf("example-robot-data:pr2_description/urdf/pr2.urdf")
    assert path.is_file() and path.name == "pr2.urdf"
    assert "cmeel.prefix" in str(path)
    with pytest.raises(InvalidConfig):
        find_urdf("example-robot-data:no_such/robot.urdf")
    with pytest.raises(InvalidConfig):
        find_urdf("/abs/path/pr2.urdf")


def test_default_robot(robot):
    assert robot.joint_names == (
        "r_shoulder_pan_joint",
        "r_shoulder_lift_joint",
        "r_upper_arm_roll_joint",
        "r_elbow_flex_joint",
        "r_forearm_roll_joint",
        "r_wrist_flex_joint",
        "r_wrist_roll_joint",
    )
    assert robot.nv == 7 and robot.nq == 9
    assert robot.continuous.tolist() == [False, False, False, False, True, False, True]
    assert np.all(np.isinf(robot.lower[robot.continuous]))
    assert np.all(np.isinf(robot.upper[robot.continuous]))
    # the URDF's soft limits (<limit> is -2.2853981634 and 0.0)
    assert robot.lower[0] == pytest.approx(-2.1353981634) and robot.upper[3] == -0.15
    assert robot.velocity.tolist() == pytest.approx([2.088, 2.082, 3.27, 3.3, 3.6, 3.078, 3.6])
    assert robot.acceleration.shape == (7,) and robot.jerk.shape == (7,)
    assert robot.torso == 0.15 and robot.position_margin == 0.02
    assert robot.urdf == "example-robot-data:pr2_description/urdf/pr2.urdf"
    with pytest.raises(ValueError):
        robot.lower[0] = 0.0  # read-only


def test_torso_raises_the_arm(robot):
    high = load_robot(torso=0.25)
    p0, r0 = robot.fk(robot.rest, SPONGE)
    p1, r1 = high.fk(high.rest, SPONGE)
    np.testing.assert_allclose(p1 - p0, [0.0, 0.0, 0.10], atol=1e-12)
    np.testing.assert_allclose(r1, r0, atol=1e-12)
    with pytest.raises(InvalidConfig, match="torso_lift_joint") as exc:
        load_robot(torso=0.5)
    assert exc.value.field == "torso"


def test_base_pose_moves_the_world(robot):
    pose = np.array([0.7, -0.2, 0.9])
    moved = load_robot(base_pose=pose)
    p0, r0 = robot.fk(robot.rest, SPONGE)
    p1, r1 = moved.fk(moved.rest, SPONGE)
    c, s = math.cos(pose[2]), math.sin(pose[2])
    rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    np.testing.assert_allclose(p1, rz @ p0 + [0.7, -0.2, 0.0], atol=1e-12)
    np.testing.assert_allclose(r1, rz @ r0, atol=1e-12)
    np.testing.assert_array_equal(moved.base_pose, pose)


def test_world_is_base_link(robot):
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.to_config(robot.rest))
    base = data.oMf[robot.model.getFrameId("base_link")]
    np.testing.assert_allclose(base.homogeneous, np.eye(4), atol=1e-12)


def test_fk_offset_matches_contact_frame(robot):
    model, fid = robot.contact_model(SPONGE)
    data = model.createData()
    rng = np.random.default_rng(1)
    for _ in range(5):
        a = rng.uniform(-2.0, 0.0, 7)
        pin.framesForwardKinematics(model, data, robot.to_config(a))
        p, r = robot.fk(a, SPONGE)
        np.testing.assert_allclose(p, data.oMf[fid].translation, atol=1e-12)
        np.testing.assert_allclose(r, data.oMf[fid].rotation, atol=1e-12)
        # The offset is 0.12 m along the mounting point's z; contact z is M's -z.
        pm, rm = robot.fk(a)
        np.testing.assert_allclose(p, pm + 0.12 * rm[:, 2], atol=1e-9)
        np.testing.assert_allclose(r[:, 2], -rm[:, 2], atol=1e-6)


def test_config_round_trip_and_unwrapping(robot):
    rng = np.random.default_rng(2)
    for _ in range(20):
        a = rng.uniform(-8.0, 8.0, 7)
        a[~robot.continuous] = rng.uniform(
            robot.lower[~robot.continuous], robot.upper[~robot.continuous]
        )
        q = robot.to_config(a)
        assert q.shape == (9,)
        # Reference close to the true angles: recovered exactly, including 2 pi turns.
        np.testing.assert_allclose(robot.to_angles(q, reference=a + 0.3), a, atol=1e-12)
        b = robot.to_angles(q)
        assert np.all(np.abs(b[robot.continuous]) <= math.pi + 1e-12)
        np.testing.assert_allclose(robot.to_config(b), q, atol=1e-12)
    # A sweep of the wrist roll across +-pi, converted sample by sample, never jumps.
    sweep = np.linspace(2.5, 9.0, 200)
    ref = robot.rest.copy()
    out = []
    for v in sweep:
        a = robot.rest.copy()
        a[6] = v
        ref = robot.to_angles(robot.to_config(a), reference=ref)
        out.append(ref[6])
    np.testing.assert_allclose(out, sweep, atol=1e-12)


@pytest.mark.parametrize(
    ("edit", "field", "needle"),
    [
        (lambda d: d["limits"].__setitem__("acceleration", [1.0] * 6), "limits.acceleration", "7"),
        (lambda d: d["limits"]["jerk"].__setitem__(3, 0.0), "limits.jerk", "r_elbow_flex_joint"),
        # implausibly low limits (a plan of hours, a proof of tens of GB): MIN_LIMITS
        (lambda d: d["limits"]["jerk"].__setitem__(1, 1e-3), "limits.jerk", "plausible"),
        (lambda d: d["limits"]["acceleration"].__setitem__(0, 1e-3), "limits.acceleration", "1"),
        (lambda d: d["limits"].__setitem__("velocity_scale", 1e-3), "limits.velocity", "scale"),
        (lambda d: d.__setitem__("arm_joints", d["arm_joints"][:3]), "arm_joints", "at least 5"),
        (lambda d: d.__setitem__("workspace", [1e9, 0.0, 0.0]), "workspace", "metres"),
        (
            lambda d: d["limits"]["acceleration"].__setitem__(0, -1.0),
            "limits.acceleration",
            "r_shoulder_pan_joint",
        ),
        (
            lambda d: d["limits"].__setitem__("velocity", [2.0, 2.0, 3.0, 3.0, 3.0, 3.5, 3.0]),
            "limits.velocity",
            "r_wrist_flex_joint",
        ),
        (
            lambda d: d["limits"].__setitem__("velocity_scale", 1.5),
            "limits.velocity_scale",
            "tighten",
        ),
        (
            lambda d: d["limits"].__setitem__("position_margin", -0.1),
            "limits.position_margin",
            "non-negative",
        ),
        (lambda d: d["arm_joints"].__setitem__(2, "no_such_joint"), "arm_joints", "no_such_joint"),
        (lambda d: d["tool_mount"].__setitem__("frame", "nope"), "tool_mount.frame", "nope"),
        (lambda d: d.__setitem__("base_pose", [0.0, 0.0]), "base_pose", "yaw"),
        (lambda d: d["rest"].__setitem__(3, 1.0), "rest", "r_elbow_flex_joint"),
        # the rest pose's shoulder lift (-0.33) is 0.0236 rad inside its soft limit (-0.3536)
        (
            lambda d: d["limits"].__setitem__("position_margin", 0.0237),
            "rest",
            "r_shoulder_lift_joint.*within limits.position_margin.*URDF soft limits",
        ),
        (lambda d: d["rest"].__setitem__(1, -0.36), "rest", "outside its URDF soft limits"),
        (lambda d: d["limits"].__setitem__("soft_limits", "yes"), "limits.soft_limits", "true"),
        (
            lambda d: d["fixed_joints"].__setitem__("torso_lift_joint", 0.01),
            "fixed_joints",
            r"torso_lift_joint.*soft limits \[0.0115, 0.305\]",
        ),
        (lambda d: d.__setitem__("colour", "blue"), "colour", "unknown"),
        (lambda d: d["fixed_joints"].__setitem__("torso_lift_joint", 0.4), "fixed_joints", "torso"),
        (lambda d: d.pop("limits"), "limits", "missing"),
        (lambda d: d.__setitem__("urdf", "example-robot-data:x/y.urdf"), "urdf", "x/y.urdf"),
    ],
)
def test_validation_errors(tmp_path, edit, field, needle):
    path = _write(tmp_path, edit)
    with pytest.raises(InvalidConfig, match=needle) as exc:
        load_robot(path)
    assert exc.value.field == field
    assert str(path) in str(exc.value)


def test_a_margin_just_short_of_the_rest_pose_is_accepted(tmp_path):
    """The edge of the rest-in-margin rule (0.0237 is refused above)."""
    robot = load_robot(
        _write(tmp_path, lambda d: d["limits"].__setitem__("position_margin", 0.0235))
    )
    assert robot.position_margin == 0.0235


#: The PR2 URDF's <safety_controller> soft limits of the right arm's limited joints.
PR2_SOFT = {
    "r_shoulder_pan_joint": (-2.1353981634, 0.564601836603),
    "r_shoulder_lift_joint": (-0.3536, 1.2963),
    "r_upper_arm_roll_joint": (-3.75, 0.65),
    "r_elbow_flex_joint": (-2.1213, -0.15),
    "r_wrist_flex_joint": (-1.994, -0.1),
}


def test_soft_limits_narrow_the_position_limits(robot, tmp_path):
    """By default the planner holds the URDF's safety-controller soft limits (the PR2's
    are 0.1-0.15 rad inside <limit>); ``limits.soft_limits: false`` plans to <limit>."""
    hard = load_robot(
        _write(
            tmp_path,
            lambda d: (d["limits"].update(soft_limits=False), d["rest"].__setitem__(1, -0.4)),
        )
    )
    assert not hard.soft_limits
    for name, (lo, hi) in PR2_SOFT.items():
        i = robot.joint_names.index(name)
        assert (robot.lower[i], robot.upper[i]) == (lo, hi)
        assert hard.lower[i] < lo - 0.09 and hard.upper[i] > hi + 0.09
        assert robot.soft_limits[name] == (lo, hi)
    assert robot.soft_limits["torso_lift_joint"] == (0.0115, 0.305)
    for name in ("r_forearm_roll_joint", "r_wrist_roll_joint"):  # continuous: no soft range
        i = robot.joint_names.index(name)
        assert robot.continuous[i] and robot.lower[i] == -np.inf
    # a held joint at the edges of its soft range (the torso: 0.0115 m) is accepted
    assert load_robot(torso=0.0115).torso == 0.0115
    with pytest.raises(InvalidConfig, match="soft limits") as exc:
        load_robot(torso=0.0114)
    assert exc.value.field == "torso"
    unsoft = _write(tmp_path, lambda d: d["limits"].update(soft_limits=False))
    assert load_robot(unsoft, torso=0.0).torso == 0.0  # <limit> lower: 0 m


def test_panda_soft_limits_equal_its_limits():
    """The Panda's URDF gives soft limits equal to <limit>: nothing narrows."""
    panda = load_robot("panda")
    for i, name in enumerate(panda.joint_names):
        assert panda.soft_limits[name] == (panda.lower[i], panda.upper[i])


def test_velocity_tightening(tmp_path):
    slow = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
    r = load_robot(
        _write(tmp_path, lambda d: d["limits"].update(velocity=slow, velocity_scale=0.5))
    )
    np.testing.assert_allclose(r.velocity, 0.5)


def test_missing_and_malformed_files(tmp_path):
    with pytest.raises(InvalidConfig, match="not found"):
        load_robot(tmp_path / "none.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("limits: [1, 2\n")
    with pytest.raises(InvalidConfig, match="malformed"):
        load_robot(bad)


def test_fk_many_matches_fk(robot):
    rng = np.random.default_rng(7)
    angles = rng.uniform(-2.0, 0.0, (5, 7))
    pos, rot = robot.fk_many(angles, SPONGE)
    assert pos.shape == (5, 3) and rot.shape == (5, 3, 3)
    for k in range(5):
        p, r = robot.fk(angles[k], SPONGE)
        np.testing.assert_allclose(pos[k], p, atol=1e-12)
        np.testing.assert_allclose(rot[k], r, atol=1e-12)
    with pytest.raises(TypeError):
        robot.fixed_joints["torso_lift_joint"] = 0.3  # read-only mapping
    # the positions alone (the transitions' clearance): fk_many's, bit for bit
    many = rng.uniform(-3.0, 3.0, (200, 7))
    for offset in (SPONGE, None):
        assert (
            robot.fk_positions(many, offset).tobytes() == robot.fk_many(many, offset)[0].tobytes()
        )


# --- bundled robots, tool mount, SRDF geometry -------------------------------------


@pytest.mark.parametrize(("name", "n"), [("pr2", 7), ("panda", 7), ("ur5", 6)])
def test_bundled_robots_load_by_name(name, n):
    from planner.robot import bundled_robots

    assert name in bundled_robots()
    r = load_robot(name)
    assert r.name == name and r.nv == n and len(r.joint_names) == n
    assert r.urdf_path.is_file() and r.srdf_path.is_file()
    assert r.source == f"planner.robots/{name}.yaml"
    lim = ~r.continuous
    assert np.all(r.rest[lim] >= r.lower[lim]) and np.all(r.rest[lim] <= r.upper[lim])


def test_flange_offset_composes_the_mount():
    """The PR2's mount turns tools.yaml's [0, 0, L, 1, 0, 0, 0] into the gripper-frame
    offset the PR2 always used: L along the gripper's x, contact z = gripper -x, contact
    x = gripper z."""
    r = load_robot()
    off = r.flange_offset(SPONGE)
    np.testing.assert_allclose(off, [0.12, 0, 0, 0, -0.7071068, 0, 0.7071068], atol=1e-7)
    rot = pin.Quaternion(off[6], *off[3:6]).matrix()
    np.testing.assert_allclose(rot[:, 2], [-1, 0, 0], atol=1e-7)
    np.testing.assert_allclose(rot[:, 0], [0, 0, 1], atol=1e-7)
    # fk with the offset equals the flange pose times C in F
    a = r.rest + 0.1
    p, rr = r.fk(a, SPONGE)
    data = r.model.createData()
    pin.framesForwardKinematics(r.model, data, r.to_config(a))
    ref = data.oMf[r.flange_frame_id] * pin.XYZQUATToSE3(off)
    np.testing.assert_allclose(p, ref.translation, atol=1e-9)
    np.testing.assert_allclose(rr, ref.rotation, atol=1e-9)
    # identity mount (Panda, UR5): the offset is C in the flange frame as given
    for name in ("panda", "ur5"):
        np.testing.assert_allclose(load_robot(name).flange_offset(SPONGE), SPONGE, atol=1e-12)


@pytest.mark.parametrize("name", ["pr2", "panda", "ur5"])
def test_srdf_pairs_are_real_and_clear_at_rest(name):
    """Self pairs come from the SRDF (never empty), involve a moving object, and none of
    them collides at the rest pose."""
    from planner.robot import robot_geometry

    r = load_robot(name)
    g = robot_geometry(r)
    assert len(g.self_pairs) > 5
    assert all(g.moving[i] or g.moving[j] for i, j in g.self_pairs)
    geom = pin.GeometryModel(g.geom)
    for i, j in g.self_pairs:
        geom.addCollisionPair(pin.CollisionPair(i, j))
    gd, d = geom.createData(), r.model.createData()
    assert not pin.computeCollisions(r.model, d, geom, gd, r.to_config(r.rest), False)


def test_pr2_srdf_disables_adjacent_links():
    """A pair the SRDF disables (the shoulder pan link on its torso) is not checked."""
    from planner.robot import robot_geometry

    g = robot_geometry(load_robot())
    pairs = {frozenset((g.links[i], g.links[j])) for i, j in g.self_pairs}
    assert frozenset(("r_shoulder_pan_link", "torso_lift_link")) not in pairs
    assert frozenset(("r_forearm_link", "base_link")) in pairs


def test_torso_on_a_robot_without_one():
    with pytest.raises(InvalidConfig, match="torso_joint") as exc:
        load_robot("panda", torso=0.1)
    assert exc.value.field == "torso"


@pytest.mark.parametrize(
    ("edit", "field", "needle"),
    [
        (lambda d: d.pop("srdf"), "srdf", "missing"),
        (lambda d: d.__setitem__("srdf", "example-robot-data:nope/x.srdf"), "srdf", "nope"),
        (lambda d: d.__setitem__("urdf", "no_such.urdf"), "urdf", "no such file"),
        (lambda d: d.__setitem__("footprint", [0.6]), "footprint", "length"),
        (lambda d: d.__setitem__("footprint", [670, 670]), "footprint", "metres"),
        (
            lambda d: d["tool_mount"].__setitem__("offset", [0, 0, 0, 0, 0, 0, 2]),
            "tool_mount.offset",
            "unit",
        ),
        (lambda d: d["tool_mount"].__setitem__("colour", 1), "tool_mount.colour", "unknown"),
        (lambda d: d.__setitem__("torso_joint", "head_pan_joint"), "torso_joint", "fixed_joints"),
    ],
)
def test_robot_file_errors_name_the_key(tmp_path, edit, field, needle):
    path = _write(tmp_path, edit)
    with pytest.raises(InvalidConfig, match=needle) as exc:
        load_robot(path)
    assert exc.value.field == field
    assert str(path) in str(exc.value)


def test_robot_file_paths_resolve_against_the_yaml(tmp_path):
    """urdf and srdf may be file paths, relative to the robot YAML's folder; the plan then
    names the resolved absolute files."""
    urdf = find_urdf("example-robot-data:ur_description/urdf/ur5_robot.urdf")
    srdf = find_urdf("example-robot-data:ur_description/srdf/ur5.srdf", field="srdf")
    data = yaml.safe_load((PR2_YAML.parent / "ur5.yaml").read_text())
    (tmp_path / "ur5.srdf").write_text(srdf.read_text())
    data["urdf"], data["srdf"] = str(urdf), "ur5.srdf"
    (tmp_path / "mine.yaml").write_text(yaml.safe_dump(data))
    r = load_robot(tmp_path / "mine.yaml")
    assert r.srdf_path == tmp_path / "ur5.srdf"
    assert r.file_reference("srdf") == str(tmp_path / "ur5.srdf")
    assert r.file_reference("urdf") == str(urdf)


def test_an_srdf_that_disables_everything_is_refused(tmp_path):
    from planner.robot import robot_geometry

    data = yaml.safe_load((PR2_YAML.parent / "ur5.yaml").read_text())
    links = ["base_link", "shoulder_link", "upper_arm_link", "forearm_link"]
    links += ["wrist_1_link", "wrist_2_link", "wrist_3_link", "ee_link"]
    body = "".join(
        f'<disable_collisions link1="{a}" link2="{b}"/>'
        for i, a in enumerate(links)
        for b in links[i + 1 :]
    )
    (tmp_path / "none.srdf").write_text(f'<robot name="ur5">{body}</robot>')
    data["srdf"] = "none.srdf"
    (tmp_path / "r.yaml").write_text(yaml.safe_dump(data))
    with pytest.raises(InvalidConfig, match="no self-collision pair") as exc:
        robot_geometry(load_robot(tmp_path / "r.yaml"))
    assert exc.value.field == "srdf" and "r.yaml" in str(exc.value)


def test_unknown_bundled_name():
    with pytest.raises(InvalidConfig, match="bundled"):
        load_robot("r2d2")


def _ur5_copy(tmp_path: Path, urdf_edit=None, srdf_edit=None) -> Path:
    """The UR5's robot file with its URDF or SRDF copied next to it, edited."""
    ur5 = yaml.safe_load((PR2_YAML.parent / "ur5.yaml").read_text())
    for key, edit in (("urdf", urdf_edit), ("srdf", srdf_edit)):
        if edit is None:  # the package's own file (a copied URDF loses its meshes' package)
            continue
        text = find_urdf(ur5[key], None, key).read_text()
        (tmp_path / f"ur5.{key}").write_text(edit(text))
        ur5[key] = f"ur5.{key}"
    out = tmp_path / "ur5.yaml"
    out.write_text(yaml.safe_dump(ur5))
    return out


def test_an_arm_with_a_mimic_joint_is_refused(tmp_path):
    """A plan would move a mimic joint apart from its leader (a reviewer's UR5 whose
    wrist 3 mimics wrist 2 planned and passed the check, 2.7 rad apart)."""

    def mimic(text: str) -> str:
        head, tail = text.split('<joint name="wrist_3_joint"', 1)
        body, rest = tail.split("</joint>", 1)
        return (
            head
            + '<joint name="wrist_3_joint"'
            + body
            + '<mimic joint="wrist_2_joint"/></joint>'
            + rest
        )

    with pytest.raises(InvalidConfig, match="mimics 'wrist_2_joint'") as exc:
        load_robot(_ur5_copy(tmp_path, urdf_edit=mimic))
    assert exc.value.field == "arm_joints"


def test_a_continuous_joint_without_a_limit_needs_its_velocity_in_the_robot_file(tmp_path):
    """A continuous URDF joint may have no <limit>: Pinocchio reads an infinite velocity
    limit. It was refused later, by the timing, as "field 'limits.velocity': contains NaN
    or Inf: [..., inf]", naming no file and no joint (found by a review on other arms)."""

    def unlimited(text: str) -> str:
        head, tail = text.split('<joint name="wrist_3_joint" type="revolute">', 1)
        body, rest = tail.split("</joint>", 1)
        body = body.replace(
            '<limit effort="28.0" lower="-6.28318530718" upper="6.28318530718" velocity="3.2"/>',
            "",
        )
        assert "<limit" not in body
        return head + '<joint name="wrist_3_joint" type="continuous">' + body + "</joint>" + rest

    path = _ur5_copy(tmp_path, urdf_edit=unlimited)
    with pytest.raises(InvalidConfig) as exc:
        load_robot(path)
    message = str(exc.value)
    assert exc.value.field == "limits.velocity" and str(path) in message
    assert "joint 'wrist_3_joint': the URDF gives no velocity limit" in message
    data = yaml.safe_load(path.read_text())
    data["limits"]["velocity"] = [3.15, 3.15, 3.15, 3.2, 3.2, 3.2]
    path.write_text(yaml.safe_dump(data))
    robot = load_robot(path)
    assert robot.velocity[5] == 3.2 * data["limits"].get("velocity_scale", 1.0)
    assert robot.continuous[5]


def test_an_srdf_of_another_robot_is_refused(tmp_path):
    """No pair of the SRDF names two of the URDF's links: another robot's."""
    import re

    from planner.robot.geometry import robot_geometry

    def other(text: str) -> str:
        return re.sub(r'(link[12])="([^"]+)"', r'\1="pr2_\2"', text)

    robot = load_robot(_ur5_copy(tmp_path, srdf_edit=other))
    with pytest.raises(InvalidConfig, match="no pair names two of its links") as exc:
        robot_geometry(robot)
    assert exc.value.field == "srdf" and "pr2_" in str(exc.value)


def test_the_whole_robots_srdf_with_a_part_of_its_urdf_is_taken(tmp_path):
    """A pair naming a link the URDF lacks, beside pairs of its own, is skipped (as MoveIt
    does): example-robot-data's talos_left_arm.urdf with talos.srdf was refused (found by
    a review on other arms). The pair skipped is checked like any enabled one."""
    from planner.robot.geometry import robot_geometry

    robot = load_robot(
        _ur5_copy(
            tmp_path,
            srdf_edit=lambda t: t.replace('link1="base_link"', 'link1="torso_lift_link"', 1),
        )
    )
    geometry = robot_geometry(robot)
    (tmp_path / "own").mkdir()
    full = robot_geometry(load_robot(_ur5_copy(tmp_path / "own", srdf_edit=lambda t: t)))
    assert len(geometry.self_pairs) >= len(full.self_pairs)


@pytest.mark.parametrize("angles", [0.5, [0.1, 0.2], [[0.1] * 3]])
def test_fk_many_names_the_shape_it_needs(angles):
    """A scalar raised an IndexError from the rotations' allocation before the check."""
    from planner.pipeline import get_robot

    with pytest.raises(ValueError, match=r"angles must have shape \(K, 7\)"):
        get_robot(None).fk_many(angles)


def test_mesh_packages_are_found_through_ros_package_path(tmp_path, monkeypatch):
    """A URDF written away from its meshes (xacro into /tmp) could only be read with a
    symlink: ROS_PACKAGE_PATH was not honoured (found by a review on other arms). It is,
    after the URDF's ancestors, and so is AMENT_PREFIX_PATH's share/."""
    from planner.checks.meshes import collision_geometry
    from planner.robot.geometry import _full_geometry, robot_geometry

    ur5 = yaml.safe_load((PR2_YAML.parent / "ur5.yaml").read_text())
    share = find_urdf(ur5["urdf"], None, "urdf").parents[4]  # .../share
    assert (share / "example-robot-data").is_dir() and share.name == "share"
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    path = _ur5_copy(tmp_path, urdf_edit=lambda text: text)
    with pytest.raises(InvalidConfig, match="set ROS_PACKAGE_PATH") as exc:
        robot_geometry(load_robot(path))
    assert "mesh package 'example-robot-data'" in str(exc.value)
    for variable, value in (
        ("ROS_PACKAGE_PATH", f"{tmp_path / 'none'}{os.pathsep}{share}"),
        ("ROS_PACKAGE_PATH", str(share / "example-robot-data")),
        ("AMENT_PREFIX_PATH", str(share.parent)),
    ):
        with monkeypatch.context() as env:
            env.setenv(variable, value)
            _full_geometry.cache_clear()  # each lookup from the start
            collision_geometry.cache_clear()
            assert robot_geometry(load_robot(path)).self_pairs
            assert collision_geometry(tmp_path / "ur5.urdf").ngeoms > 0  # the check's


@pytest.mark.parametrize(
    "edit,words",
    [
        (
            lambda t: t.replace(' velocity="3.15"/>', "/>", 1),
            "joint 'shoulder_pan_joint' (revolute) has no <limit velocity=...>",
        ),
        (
            lambda t: t.replace('xyz="0.0 0.0 0.09465"', 'xyz="0 0 ${d}"', 1),
            "xacro FILE.urdf.xacro",
        ),
    ],
)
def test_a_urdf_pinocchio_refuses_is_told_why(tmp_path, edit, words):
    """Pinocchio says only "does not contain a valid URDF model" of a xacro file and of a
    revolute joint without its limits (found by a review on other arms)."""
    with pytest.raises(InvalidConfig, match="Pinocchio cannot read the URDF") as exc:
        load_robot(_ur5_copy(tmp_path, urdf_edit=edit))
    assert words in str(exc.value) and exc.value.field == "urdf"
