"""The mutation suite of ``cleanplan check``: real plans of all three robots, tampered with
one way at a time, in memory; every tampering is caught: the report fails (naming the
check that catches it) or the plan is refused as malformed (exit 2, naming the field).

The plans (tests/conftest.py, planned once per session): the sponge on the PR2's small
surface, the squeegee on the same surface, and the sponge on the Panda's and the UR5's
small surfaces near z = 0. The README's table "What `cleanplan check` catches" lists
these mutations.
"""

from __future__ import annotations

import copy
import importlib.resources
import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from conftest import robot_plan_json
from planner.check import CheckTolerances, check_plan
from planner.errors import InvalidConfig

RELAXED = CheckTolerances(coverage_min=0.0)


def plan_of(which: str) -> dict:
    """``robot[-tool][-nojerk]``: a cached real plan (``nojerk``: strokes timed without
    jerk limits)."""
    robot, *rest = which.split("-")
    tool = next((r for r in rest if r != "nojerk"), "sponge")
    return json.loads(robot_plan_json(robot, tool, stroke_jerk="nojerk" not in rest))


def columns(plan: dict, key: str) -> np.ndarray:
    return np.array([p[key] for p in plan["points"]], dtype=float)


def set_columns(plan: dict, key: str, values: np.ndarray) -> None:
    for p, row in zip(plan["points"], values, strict=True):
        p[key] = row.tolist() if np.ndim(row) else float(row)


def scale_time(plan: dict, factor: float) -> None:
    """The same path ``factor`` times faster (a plan timed with looser limits)."""
    set_columns(plan, "time_from_start", columns(plan, "time_from_start") / factor)
    set_columns(plan, "velocities", columns(plan, "velocities") * factor)
    set_columns(plan, "accelerations", columns(plan, "accelerations") * factor**2)


def contact_rows(plan: dict) -> np.ndarray:
    return np.flatnonzero([p["contact"] for p in plan["points"]])


# ---- the mutations: (robot plan, tamper(plan, tmp_path) -> check_plan kwargs) ------------


def truncate(plan, _):
    plan["points"] = plan["points"][: len(plan["points"]) // 4]


def time_backwards(plan, _):
    pts = plan["points"]
    pts[50]["time_from_start"], pts[51]["time_from_start"] = (
        pts[51]["time_from_start"],
        pts[50]["time_from_start"],
    )


def duplicate_time(plan, _):
    plan["points"][80]["time_from_start"] = plan["points"][79]["time_from_start"]


def past_position_limit(plan, _):
    """Shoulder lift 1e-3 rad past its URDF limit on the samples nearest it."""
    urdf_upper = {"panda_joint2": 1.7628, "shoulder_lift_joint": 2 * math.pi}
    j = next(k for k, n in enumerate(plan["joint_names"]) if n in urdf_upper)
    upper = urdf_upper[plan["joint_names"][j]]
    i = len(plan["points"]) // 2
    plan["points"][i]["positions"][j] = upper + 1e-3


def velocity_scaled(plan, _):
    set_columns(plan, "velocities", columns(plan, "velocities") * 1.02)


def acceleration_spike(plan, _):
    plan["points"][len(plan["points"]) // 3]["accelerations"][1] += 5.0


def swap_joint_names(plan, _):
    names = plan["joint_names"]
    names[1], names[3] = names[3], names[1]


def wrong_urdf(plan, _):
    plan["robot"]["urdf"] = "example-robot-data:panda_description/urdf/panda.urdf"


def widened_urdf_copy(plan, tmp_path):
    """A local copy of the PR2 URDF whose elbow may bend 0.5 rad further."""
    from planner.checks.robot_file import read_robot_file

    text = read_robot_file("pr2").urdf_path.read_text()
    joint = text.index('<joint name="r_elbow_flex_joint"')
    start = text.index('upper="', joint) + len('upper="')
    end = text.index('"', start)
    local = tmp_path / "widened.urdf"
    local.write_text(text[:start] + "0.5" + text[end:])
    plan["robot"]["urdf"] = str(local)


def mimic_wrist(plan, tmp_path):
    """Checked against a robot file whose URDF (a local copy of the UR5's) makes the last
    wrist joint mimic the one before: a replay would hold it still."""
    from planner.checks.robot_file import read_robot_file

    robot = read_robot_file("ur5")
    text = robot.urdf_path.read_text()
    joint = text.index('<joint name="wrist_3_joint"')
    end = text.index("</joint>", joint)
    local = tmp_path / "mimic.urdf"
    local.write_text(text[:end] + '<mimic joint="wrist_2_joint"/>' + text[end:])
    yaml_text = (importlib.resources.files("planner.robots") / "ur5.yaml").read_text()
    robot_file = tmp_path / "ur5-mimic.yaml"
    robot_file.write_text(
        yaml_text.replace("example-robot-data:ur_description/urdf/ur5_robot.urdf", str(local))
    )
    return {"robot": str(robot_file)}


def wrong_srdf(plan, _):
    plan["robot"]["srdf"] = "example-robot-data:panda_description/srdf/panda.srdf"


def base_moved(plan, _):
    """The base 1 cm from where the plan was made for (``--base``)."""
    base = tuple(plan["robot"]["base_pose"])
    plan["robot"]["base_pose"][0] += 0.01
    return {"base": base}


def base_moved_sideways(plan, _):
    """Without ``--base``: the whole path 1 cm sideways on the surface it was planned for;
    its strokes, which reach to within 2 mm of the surface's edge, now end beyond it."""
    plan["robot"]["base_pose"][1] += 0.01


def tool_offset_changed(plan, _):
    plan["tool"]["offset"][2] += 0.005


def other_tool(plan, _):
    plan["tool"]["name"] = "scrubber"


def tool_class_claimed(plan, _):
    plan["tool"]["class"] = "omnidirectional"


def surface_file_moved(plan, tmp_path):
    """The plan is checked against the surface it was meant for, 1 mm higher."""
    surface = copy.deepcopy(plan["surface"])
    surface["origin"][2] += 0.001
    path = tmp_path / "surface.yaml"
    path.write_text(yaml.safe_dump(surface))
    return {"surface": path}


def flipped_contact(plan, _):
    for p in plan["points"]:
        p["contact"] = not p["contact"]


def nan_position(plan, _):
    plan["points"][10]["positions"][2] = float("nan")


def link_into_table(plan, _):
    """The surface raised until the nearest link is 1 mm below the table top."""
    clear = check_plan(plan, RELAXED)["table_clearance"].value
    plan["surface"]["origin"][2] += clear + 0.001
    return {"tolerances": CheckTolerances(contact_distance=0.1, above_tolerance=0.1)}


def limits_loosened(plan, _):
    """Declared limits 10x the robot file's, and the plan timed 3x faster (9x the
    acceleration): a plan made with a robot YAML that allows 10x."""
    for key in ("velocity", "acceleration", "jerk"):
        plan["limits"][key] = [10 * v for v in plan["limits"][key]]
    scale_time(plan, 3.0)


def infinite_jerk_limit(plan, _):
    plan["limits"]["jerk"] = [1e300] * len(plan["joint_names"])


def jerk_claim(plan, _):
    """Strokes timed without jerk limits that claim them."""
    plan["report"]["timings"]["jerk_limited"] = True


def dropped_wrist(plan, _):
    j = plan["joint_names"].index("r_wrist_roll_joint")
    del plan["joint_names"][j]
    for p in plan["points"]:
        for key in ("positions", "velocities", "accelerations"):
            del p[key][j]
    for key in plan["limits"]:
        del plan["limits"][key][j]


def squeegee_rolled(plan, _):
    j = plan["joint_names"].index("r_wrist_roll_joint")
    for p in plan["points"]:
        p["positions"][j] += math.pi / 2


def never_touches(plan, _):
    for p in plan["points"]:
        p["contact"] = False
    return {"tolerances": RELAXED}


def coverage_inflated(plan, _):
    """The second half of the contact samples flagged off; the report still says ~1."""
    rows = contact_rows(plan)
    for i in rows[rows.size // 2 :]:
        plan["points"][i]["contact"] = False
    return {"tolerances": RELAXED}


def held_joint_changed(plan, _):
    plan["robot"]["fixed_joints"]["torso_lift_joint"] = 0.40  # URDF travel 0..0.31 m


def held_joint_past_soft_limit(plan, _):
    # inside <limit> (upper 1.3963), past the safety controller's soft upper limit 1.2963
    plan["robot"]["fixed_joints"]["l_shoulder_lift_joint"] = 1.35


def held_joint_dropped(plan, _):
    del plan["robot"]["fixed_joints"]["l_elbow_flex_joint"]


def soft_limits_not_held(plan, _):
    # the plan claims it was made with limits.soft_limits: false (checked against pr2.yaml)
    plan["robot"]["soft_limits"] = False


def base_frame_changed(plan, _):
    plan["robot"]["base_frame"] = "torso_lift_link"


def position_moved(plan, _):
    """One joint of one mid-stroke sample moved by 2 mrad, velocities and accelerations
    left as they were (the finite differences' tolerance must not grow with the jerk
    the move itself makes)."""
    rows = contact_rows(plan)
    plan["points"][int(rows[rows.size // 2])]["positions"][0] += 0.002


def time_stretched(plan, _):
    set_columns(plan, "time_from_start", columns(plan, "time_from_start") * 1.02)


def duration_misstated(plan, _):
    """The summary claims a plan 10 % shorter than its samples (the samples unchanged)."""
    plan["report"]["duration"] *= 0.9


def other_robot(plan, _):
    return {"robot": "panda"}


#: (id, plan, tamper, failing checks the report must contain, or the InvalidConfig field)
MUTATIONS = [
    ("truncated", "pr2", truncate, {"rest", "coverage", "coverage_reported", "duration_reported"}),
    ("time_backwards", "ur5", time_backwards, {"time_increasing"}),
    ("duplicate_time", "panda", duplicate_time, {"time_increasing"}),
    ("past_position_limit", "ur5", past_position_limit, {"position_limits"}),
    ("velocity_x1.02", "pr2", velocity_scaled, {"fd_velocity"}),
    ("acceleration_spike", "panda", acceleration_spike, {"acceleration_samples"}),
    ("swapped_joint_names", "ur5", swap_joint_names, {"robot_match", "contact_distance"}),
    ("wrong_urdf", "pr2", wrong_urdf, {"robot_match"}),
    ("widened_urdf_copy", "pr2", widened_urdf_copy, {"robot_match"}),
    ("wrong_srdf", "ur5", wrong_srdf, {"robot_match"}),
    ("base_moved_1cm", "ur5", base_moved, {"robot_match"}),
    ("base_moved_1cm_sideways", "pr2", base_moved_sideways, {"contact_inside"}),
    ("tool_offset_changed", "panda", tool_offset_changed, {"tool_match", "contact_distance"}),
    ("other_tool", "pr2", other_tool, {"tool_match"}),
    ("tool_class_claimed", "pr2-squeegee", tool_class_claimed, {"tool_match"}),
    ("surface_file_moved_1mm", "pr2", surface_file_moved, {"surface_match"}),
    ("flipped_contact", "pr2-squeegee", flipped_contact, {"contact_distance"}),
    ("nan", "ur5", nan_position, {"finite"}),
    ("link_1mm_into_table", "panda", link_into_table, {"table_clearance"}),
    ("limits_loosened_10x", "pr2", limits_loosened, {"plan_limits", "acceleration_samples"}),
    ("infinite_jerk_limit", "ur5", infinite_jerk_limit, {"plan_limits"}),
    ("false_jerk_claim", "panda-nojerk", jerk_claim, {"jerk_strokes"}),
    ("squeegee_rolled", "pr2-squeegee", squeegee_rolled, {"working_direction"}),
    ("never_touches", "ur5", never_touches, {"contact_distance", "coverage_reported"}),
    ("coverage_inflated", "panda", coverage_inflated, {"coverage_reported"}),
    ("held_joint_past_limit", "pr2", held_joint_changed, {"position_limits", "soft_limits"}),
    ("held_joint_past_soft_limit", "pr2", held_joint_past_soft_limit, {"soft_limits"}),
    # the dropped left elbow is left at its neutral 0, past its soft upper limit -0.15
    ("held_joint_dropped", "pr2", held_joint_dropped, {"robot_match", "soft_limits"}),
    ("soft_limits_not_held", "pr2", soft_limits_not_held, {"robot_match"}),
    ("base_frame_changed", "pr2", base_frame_changed, {"robot_match"}),
    ("time_stretched", "ur5", time_stretched, {"fd_velocity", "duration_reported"}),
    ("duration_misstated", "panda", duration_misstated, {"duration_reported"}),
    ("position_moved_2mrad", "pr2", position_moved, {"fd_velocity", "fd_acceleration"}),
    ("dropped_wrist_column", "pr2", dropped_wrist, "joint_names"),
    ("other_robot", "ur5", other_robot, "joint_names"),
    ("mimic_wrist", "ur5", mimic_wrist, "joint_names"),
    ("normal_zero", "pr2", lambda p, _: p["surface"].update(normal=[0, 0, 0]), "surface.normal"),
    (
        "normal_along_yaw",
        "pr2",
        lambda p, _: p["surface"].update(normal=[1, 0, 0]),
        "surface.normal",
    ),
    (
        "normal_1e-300",
        "ur5",
        lambda p, _: p["surface"].update(normal=[0, 0, 1e-300]),
        "surface.normal",
    ),
    (
        "normal_not_unit",
        "panda",
        lambda p, _: p["surface"].update(normal=[0, 0, 2]),
        "surface.normal",
    ),
]


def test_the_plans_pass_untampered():
    for which in ("pr2", "pr2-squeegee", "panda", "ur5", "panda-nojerk"):
        report = check_plan(plan_of(which))
        assert report.passed, (which, report.table())


@pytest.mark.parametrize(
    ("which", "tamper", "caught"),
    [pytest.param(w, t, c, id=i) for i, w, t, c in MUTATIONS],
)
def test_mutation_is_caught(which, tamper, caught, tmp_path, recwarn):
    plan = plan_of(which)
    kwargs = tamper(plan, tmp_path) or {}
    tolerances = kwargs.pop("tolerances", CheckTolerances())
    if isinstance(caught, str):
        with pytest.raises(InvalidConfig) as err:
            check_plan(plan, tolerances, **kwargs)
        assert err.value.field == caught
        return
    report = check_plan(plan, tolerances, **kwargs)
    assert not report.passed
    assert caught <= set(report.failed), report.table()
    assert not [w for w in recwarn if issubclass(w.category, RuntimeWarning)]


def test_at_least_25_kinds_on_all_three_robots():
    assert len({m[0] for m in MUTATIONS}) >= 25
    assert {m[1].partition("-")[0] for m in MUTATIONS} == {"pr2", "panda", "ur5"}


def test_infinite_or_out_of_range_tolerances_are_refused():
    for name, value in (("jerk_factor", math.inf), ("resample_rate", 1e7), ("coverage_min", 1.5)):
        with pytest.raises(InvalidConfig) as err:
            CheckTolerances(**{name: value})
        assert err.value.field == name


def test_readme_lists_every_mutation():
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    section = readme.split("## What `cleanplan check` catches", 1)[1].split("\n## ", 1)[0]
    for mutation_id, *_ in MUTATIONS:
        assert f"`{mutation_id}`" in section, mutation_id
