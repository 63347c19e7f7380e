"""``cleanplan check``'s own bad input: exit 2 and one line naming the file, field or
option, nothing else on stderr (no Pinocchio XML noise, no RuntimeWarning), and the
options that say what the plan must be for (``--robot``, ``--surface``, ``--tool``)."""

from __future__ import annotations

import copy
import dataclasses
import json
import warnings

import pytest
import yaml

from planner.check import CheckTolerances, FiniteDifferenceTolerance
from planner.checks.tolerances import RANGES
from planner.cli import main
from planner.cli.settings import parse_set


def write(tmp_path, plan: dict, name: str = "plan.json"):
    path = tmp_path / name
    path.write_text(json.dumps(plan))
    return path


def run(args, capfd):
    code = main(["check", *map(str, args)])
    out, err = capfd.readouterr()
    return code, out, err


@pytest.mark.parametrize(
    ("setting", "option"),
    [
        ("resample_rate=-1", "resample_rate"),
        ("resample_rate=0", "resample_rate"),
        ("resample_rate=1e7", "resample_rate"),
        ("coverage_min=1.5", "coverage_min"),
        ("jerk_factor=inf", "jerk_factor"),
        ("coverage_resolution=0", "coverage_resolution"),
        ("table_penetration=nan", "table_penetration"),
    ],
)
def test_out_of_range_settings_exit_2_naming_the_option(
    setting, option, real_plan, tmp_path, capfd
):
    code, out, err = run([write(tmp_path, real_plan), "--set", setting], capfd)
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and option in err


#: Values no tolerance accepts: not numbers, not finite, negative, not KEY=VALUE.
BAD_VALUES = ["abc", "", "nan", "inf", "-1", "1e400", "1,2", "relative=abc", "relative=-1"]


def test_every_tolerance_with_a_bad_value_exits_2_in_one_line_naming_it(real_plan, tmp_path, capfd):
    plan = write(tmp_path, real_plan)
    for name in (f.name for f in dataclasses.fields(CheckTolerances)):
        for value in BAD_VALUES:
            code, out, err = run([plan, "--set", f"{name}={value}"], capfd)
            assert code == 2 and out == "", (name, value, err)
            assert len(err.strip().splitlines()) == 1, (name, value, err)
            assert f"--set {name}:" in err and "internal error" not in err, (name, value, err)


@pytest.mark.parametrize(
    "value",
    ["0.01", "relative=0.01,relative=0.02", "bogus=1", "relative=2", "jerk_factor=11",
     "relative=0.01;jerk_factor=2"],
)  # fmt: skip
@pytest.mark.parametrize("name", ["fd_velocity", "fd_acceleration"])
def test_a_malformed_finite_difference_tolerance_names_it(name, value, tmp_path, capfd):
    """Refused before the plan is read (the file need not exist)."""
    code, out, err = run([tmp_path / "absent.json", "--set", f"{name}={value}"], capfd)
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1, err
    assert f"--set {name}:" in err and "internal error" not in err, err


def test_every_tolerance_is_settable_by_set():
    """Each field, given by ``--set`` as text, reaches CheckTolerances with its type."""
    for f in dataclasses.fields(CheckTolerances):
        default = getattr(CheckTolerances(), f.name)
        if isinstance(default, FiniteDifferenceTolerance):
            text, want = "relative=0.25, jerk_factor=3", FiniteDifferenceTolerance(0.25, 3.0)
        else:  # a value inside its range, other than the default
            low, high, _ = RANGES[f.name]
            want = low + (high - low) / 8
            text = repr(want)
        got = getattr(parse_set([f"{f.name}={text}"], CheckTolerances, "check"), f.name)
        assert got == want, f.name
    partial = parse_set(["fd_acceleration=jerk_factor=4"], CheckTolerances, "check")
    assert partial.fd_acceleration == FiniteDifferenceTolerance(relative=1e-3, jerk_factor=4.0)


def test_a_finite_difference_tolerance_set_on_the_command_line_is_applied(
    real_plan, tmp_path, capfd
):
    plan = write(tmp_path, real_plan)
    code, out, err = run([plan, "--set", "fd_acceleration=relative=0.01,jerk_factor=2"], capfd)
    assert code == 0 and err == "", err
    code, out, _ = run([plan, "--set", "fd_velocity=relative=0,jerk_factor=0"], capfd)
    failed = {line.split()[0] for line in out.splitlines() if " FAIL " in line}
    assert code == 4 and failed == {"fd_velocity"}, out


def test_absurd_resampling_is_refused_up_front(real_plan, tmp_path, capfd):
    """A plan of 1e4 s at 1e4 Hz needs 1e8 resampled instants: refused with the count."""
    plan = real_plan
    for p in plan["points"]:
        p["time_from_start"] *= 700.0
    code, _, err = run([write(tmp_path, plan), "--set", "resample_rate=10000"], capfd)
    assert code == 2 and "resample_rate" in err and "samples, more than" in err


@pytest.mark.parametrize("content", [b"\xff\xfe\x00binary", "[" * 100_000 + "]" * 100_000])
def test_binary_and_deeply_nested_files_exit_2(content, tmp_path, capfd):
    path = tmp_path / "plan.json"
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content)
    code, out, err = run([path], capfd)
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1 and "plan.json" in err


@pytest.mark.parametrize("urdf", ["", "<robot name='x'><link name='a'/><joint"])
def test_a_malformed_or_empty_urdf_is_one_line_without_xml_noise(urdf, real_plan, tmp_path, capfd):
    """capfd captures file descriptor 2, where Pinocchio's C++ parser prints."""
    (tmp_path / "copy.urdf").write_text(urdf)
    real_plan["robot"]["urdf"] = "copy.urdf"
    code, out, err = run([write(tmp_path, real_plan)], capfd)
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1, err
    assert "robot.urdf" in err and "copy.urdf" in err


@pytest.mark.parametrize("normal", [[0, 0, 0], [1, 0, 0], [0, 0, 1e-300], [0, 0, 2]])
def test_a_bad_normal_is_malformed_without_warnings(normal, real_plan, tmp_path, capfd):
    real_plan["surface"]["normal"] = normal
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        code, out, err = run([write(tmp_path, real_plan)], capfd)
    assert code == 2 and out == "" and "surface.normal" in err
    assert "Warning" not in err and len(err.strip().splitlines()) == 1


def _shift_times(plan: dict, by: float) -> None:
    for point in plan["points"]:
        point["time_from_start"] += by


@pytest.mark.parametrize(
    "tamper,field",
    [
        (lambda p: _shift_times(p, -1.0), "points[0].time_from_start"),  # passed before
        (lambda p: p["points"][0].update(time_from_start=10**400), "points[0].time_from_start"),
        (lambda p: p["report"].update(coverage=float("nan")), "report.coverage"),  # was exit 4
        (lambda p: p["report"].update(coverage=float("inf")), "report.coverage"),
        (lambda p: p["report"].update(duration=float("nan")), "report.duration"),
        (lambda p: p["report"].update(duration=10**400), "report.duration"),
    ],
)
def test_malformed_times_and_report_values_exit_2(tamper, field, real_plan, tmp_path, capfd):
    """A negative time from start (export refused it; the check passed it), an integer
    beyond the floats' range (was exit 1), a NaN or infinite reported coverage."""
    tamper(real_plan)
    path = tmp_path / "plan.json"
    path.write_text(json.dumps(real_plan))  # NaN and Infinity as JSON's extended literals
    code, out, err = run([str(path)], capfd)
    assert code == 2 and out == "", err
    assert field in err and len(err.strip().splitlines()) == 1, err


def test_the_plan_must_be_for_the_given_surface_tool_and_robot(real_plan, tmp_path, capfd):
    path = write(tmp_path, real_plan)
    surface = tmp_path / "table.yaml"
    surface.write_text(yaml.safe_dump(real_plan["surface"]))
    base = ",".join(str(v) for v in real_plan["robot"]["base_pose"])
    args = [path, "--surface", surface, "--tool", "sponge", "--robot", "pr2", "--base", base]
    code, out, _ = run(args, capfd)
    assert code == 0 and "surface_match" in out and "PASSED" in out
    moved = dict(real_plan["surface"], origin=[v + 0.001 for v in real_plan["surface"]["origin"]])
    surface.write_text(yaml.safe_dump(moved))
    code, out, _ = run(args, capfd)
    assert code == 4 and "surface_match" in out.split("FAILED", 1)[1]
    code, out, _ = run([path, "--tool", "scrubber"], capfd)
    assert code == 4 and "tool_match" in out.split("FAILED", 1)[1]
    code, _, err = run([path, "--robot", "ur5"], capfd)
    assert code == 2 and "joint_names" in err and "shoulder_pan_joint" in err
    code, _, err = run([path, "--tool", "mop"], capfd)
    assert code == 2 and "--tool" in err and "unknown tool" in err


def test_info_rows_are_never_pass(real_plan, tmp_path, capfd):
    """Rows that cannot fail (the interpolant's jerk, strokes that claim no jerk limit, an
    omni-directional tool's direction, no --surface) print 'info'."""
    assert real_plan["report"]["timings"]["jerk_limited"] is True  # the planner's default
    code, out, _ = run([write(tmp_path, real_plan), "-o", tmp_path / "r0.json"], capfd)
    assert code == 0
    claimed = {
        i["name"]: i["state"] for i in json.loads((tmp_path / "r0.json").read_text())["items"]
    }
    assert claimed["jerk_strokes"] == "pass"  # claimed, so checked
    unclaimed = copy.deepcopy(real_plan)
    unclaimed["report"]["timings"]["jerk_limited"] = False
    code, out, _ = run([write(tmp_path, unclaimed), "-o", tmp_path / "r.json"], capfd)
    assert code == 0
    rows = {line.split()[0]: line for line in out.splitlines()[1:-2] if line.strip()}
    for name in ("jerk_resampled", "jerk_strokes", "working_direction", "surface_match"):
        assert " info " in rows[name] and " pass " not in rows[name], rows[name]
    report = json.loads((tmp_path / "r.json").read_text())
    states = {i["name"]: i["state"] for i in report["items"]}
    assert states["jerk_strokes"] == "info" and states["rest"] == "pass"


def test_the_checks_import_nothing_of_the_planner():
    """checks/ re-derives everything itself: no import of planner outside checks/ and
    planner.errors (the robot package, tools, timing, IK are the planner's), but for the
    folders a URDF's package:// meshes resolve against (planner.urdf_file.package_dirs:
    a file lookup by ROS's rules, not a planning assumption)."""
    import ast
    from importlib import resources

    for file in resources.files("planner.checks").iterdir():
        if not file.name.endswith(".py"):
            continue
        for node in ast.walk(ast.parse(file.read_text())):
            if isinstance(node, ast.ImportFrom) and node.level == 2:
                names = {a.name for a in node.names}
                allowed = node.module == "errors" or (
                    node.module == "urdf_file" and names == {"package_dirs"}
                )
                assert allowed, (file.name, node.module, names)
            if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                assert not node.module.startswith("planner"), (file.name, node.module)
            if isinstance(node, ast.Import):
                assert not any(a.name.startswith("planner") for a in node.names), file.name


def test_reported_duration_tolerance_edge(real_plan):
    """``duration_mismatch`` (1 us): a report.duration that far from the last sample's
    time passes, 1.5x as far fails, and a plan without one gets an info row."""
    from planner.check import CheckTolerances, check_plan

    last = real_plan["points"][-1]["time_from_start"]
    tol = CheckTolerances().duration_mismatch
    for off, ok in ((0.0, True), (0.99 * tol, True), (1.5 * tol, False), (-1.5 * tol, False)):
        real_plan["report"]["duration"] = last + off
        item = check_plan(real_plan)["duration_reported"]
        assert item.passed is ok, (off, item)
    del real_plan["report"]["duration"]
    item = check_plan(real_plan)["duration_reported"]
    assert item.passed and item.info and "no report.duration" in item.detail


@pytest.mark.parametrize("segments", [2, 6])
def test_base_with_a_multi_segment_plan_exits_2(segments, real_plan, tmp_path, capfd):
    """--base was ignored on a multi-segment plan (whose segments have their own base
    poses): a wrong base passed there and failed robot_match on a one-segment plan."""
    pose = real_plan["robot"]["base_pose"]
    multi = {
        "format": "cleanplan.multi_plan/1",
        "segments": [{"base_pose": pose, "trajectory": real_plan}] * segments,
    }
    path = tmp_path / "multi.json"
    path.write_text(json.dumps(multi))
    assert main(["check", str(path), "--base", "1,2,0"]) == 2
    out, err = capfd.readouterr()
    assert out == ""
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert str(path) in err and "--base applies to single-trajectory plans" in err, err
    assert f"{segments} segments" in err, err
