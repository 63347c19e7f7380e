"""Link pairs the SRDF leaves enabled but in collision at rest: refused before any work.

Found on example-robot-data's Kinova and Unitree Z1, whose SRDFs disable no pair: the
planner left such pairs out of its scene ("in contact by default") and exited 0, and
``cleanplan check`` then refused the plan (``self_clearance``: "j2s6s200_link_1 22.99 mm
into j2s6s200_link_2"). Here the bundled UR5 with its SRDF stripped of every
``<disable_collisions>`` stands in for them."""

from __future__ import annotations

import re
from importlib import resources
from pathlib import Path

import pytest

from conftest import ROBOT_SURFACES, sample_pattern
from planner.errors import InvalidConfig
from planner.pipeline import PlanOptions, get_robot, plan_pattern
from planner.reach import run_reach
from planner.robot import find_urdf
from planner.robot.default_contact import default_contacts


def _ur5_with_srdf(tmp_path: Path, keep) -> Path:
    """The bundled UR5's robot file on a copy of its SRDF holding only the lines ``keep``
    accepts."""
    srdf = find_urdf("example-robot-data:ur_description/srdf/ur5.srdf")
    lines = [line for line in srdf.read_text().splitlines(keepends=True) if keep(line)]
    (tmp_path / "ur5.srdf").write_text("".join(lines))
    text = (resources.files("planner.robots") / "ur5.yaml").read_text()
    robot = tmp_path / "ur5.yaml"
    robot.write_text(
        text.replace("example-robot-data:ur_description/srdf/ur5.srdf", str(tmp_path / "ur5.srdf"))
    )
    return robot


@pytest.mark.parametrize("robot", [None, "panda", "ur5"])
def test_the_bundled_robots_have_no_default_contact(robot):
    assert default_contacts(get_robot(robot)) == ()


def test_a_robot_whose_srdf_leaves_touching_links_enabled_is_refused(tmp_path):
    robot = _ur5_with_srdf(tmp_path, lambda line: "disable_collisions" not in line)
    pairs = default_contacts(get_robot(str(robot)))
    assert ("upper_arm_link", "forearm_link") in pairs
    options = PlanOptions(robot=str(robot))
    with pytest.raises(InvalidConfig) as info:
        plan_pattern(sample_pattern("sponge"), ROBOT_SURFACES["ur5"], options)
    message = str(info.value)
    assert info.value.field == "disable_collisions" and "ur5.srdf" in message
    assert '<disable_collisions link1="upper_arm_link" link2="forearm_link"' in message
    with pytest.raises(InvalidConfig, match="disable_collisions"):
        run_reach(ROBOT_SURFACES["ur5"], robot=str(robot), resolution=0.05)

    # the lines the message gives, added to the SRDF, are what it takes
    srdf = tmp_path / "ur5.srdf"
    added = "".join(f"  {m}\n" for m in re.findall(r"<disable_collisions [^>]*/>", message))
    # all of them: naming 3 "(and 5 more)" took a reviewer's Tiago 4 rounds (the UR5 has 3)
    assert len(re.findall("<disable_collisions", added)) == len(pairs)
    assert "more)" not in message
    text = srdf.read_text()
    fixed = tmp_path / "fixed"
    fixed.mkdir()
    (fixed / "ur5.srdf").write_text(text.replace("</robot>", added + "</robot>"))
    yaml = robot.read_text().replace(str(srdf), str(fixed / "ur5.srdf"))
    (fixed / "ur5.yaml").write_text(yaml)
    assert default_contacts(get_robot(str(fixed / "ur5.yaml"))) == ()


def test_a_joint_named_as_a_link_plans_and_checks(tmp_path):
    """A URDF may name a joint as a link (the Unitree Z1's ``gripperStator``): the name-only
    frame lookups raised "Several frames match the filter" (exit 1). Here the UR5's
    flange joint is renamed ``tool0``, the link the tool is mounted on."""
    from planner.check import check_plan
    from planner.pipeline import write_plan

    urdf = find_urdf("example-robot-data:ur_description/urdf/ur5_robot.urdf")
    text = urdf.read_text()
    # the meshes' package://example-robot-data/... resolve beside the copy
    (tmp_path / "example-robot-data").symlink_to(urdf.parents[3], target_is_directory=True)
    (tmp_path / "ur5.urdf").write_text(
        text.replace('<joint name="wrist_3_link-tool0_fixed_joint"', '<joint name="tool0"')
    )
    yaml = (resources.files("planner.robots") / "ur5.yaml").read_text()
    robot = tmp_path / "ur5.yaml"
    robot.write_text(
        yaml.replace(
            "example-robot-data:ur_description/urdf/ur5_robot.urdf", str(tmp_path / "ur5.urdf")
        )
    )
    options = PlanOptions(robot=str(robot))
    plan = plan_pattern(sample_pattern("scrubber"), ROBOT_SURFACES["ur5"], options)
    write_plan(plan, tmp_path / "plan.json")
    report = check_plan(tmp_path / "plan.json", robot=str(robot))
    assert report.passed, report.table()
