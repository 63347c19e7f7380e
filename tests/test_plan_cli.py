"""``cleanplan plan`` and ``cleanplan check`` through :func:`planner.cli.main`.

Exit codes (docs/formats.md): 0 done, 4 infeasible (an unreachable waypoint, or a plan
that fails a check). Results on stdout, one-line messages on stderr, no partial files.
"""

from __future__ import annotations

import json
import re
from importlib.resources import files
from pathlib import Path

import pytest
import yaml

from extraction import extract_pattern, load_demonstration, load_surface, save_pattern
from planner.cli import main

SAMPLES = files("extraction.samples")
TRAINING = str(SAMPLES / "training.yaml")
#: The tool of these tests: the squeegee's few wide strokes plan fastest.
TOOL = "squeegee"
PNG = b"\x89PNG\r\n\x1a\n"


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def pattern_file(tmp_path_factory) -> Path:
    """The squeegee sample's pattern, as a pattern JSON file."""
    demo = load_demonstration(str(SAMPLES / f"{TOOL}.csv"))
    pattern = extract_pattern(demo, load_surface(TRAINING)).pattern
    path = tmp_path_factory.mktemp("pattern") / f"{TOOL}.pattern.json"
    save_pattern(pattern, path)
    return path


@pytest.fixture(scope="module")
def planned(pattern_file, tmp_path_factory) -> dict:
    """One ``cleanplan plan`` on the training surface with --csv and --figure."""
    folder = tmp_path_factory.mktemp("plan")
    out = {k: folder / f"plan.{k}" for k in ("json", "csv", "png")}
    code = main(
        [
            "plan",
            str(pattern_file),
            "--surface",
            TRAINING,
            "--tool",
            TOOL,
            "-o",
            str(out["json"]),
            "--csv",
            str(out["csv"]),
            "--figure",
            str(out["png"]),
        ]
    )
    return {"code": code, **out}


def surface_file(folder: Path, origin, size=(0.15, 0.15), yaw=0.0) -> str:
    path = folder / "surface.yaml"
    path.write_text(yaml.safe_dump({"size": list(size), "origin": list(origin), "yaw": yaw}))
    return str(path)


def test_plan_on_the_training_surface_writes_json_csv_and_png(planned, capsys):
    assert planned["code"] == 0
    plan = json.loads(planned["json"].read_text())
    assert plan["format"] == "cleanplan.joint_trajectory/1"
    assert len(plan["points"]) > 100
    assert plan["tool"]["name"] == TOOL
    assert planned["png"].read_bytes()[:8] == PNG
    header = planned["csv"].read_text().splitlines()[0].split(",")
    joints = plan["joint_names"]
    assert header == ["time_from_start", "contact"] + [
        f"{j}_{kind}" for kind in ("pos", "vel", "acc") for j in joints
    ]
    assert len(planned["csv"].read_text().splitlines()) == len(plan["points"]) + 1


def test_plan_summary_contact_time_was_null_now_json(pattern_file, tmp_path, capsys):
    out = tmp_path / "p.json"
    code, stdout, err = run(
        capsys, "plan", pattern_file, "--surface", TRAINING, "--tool", TOOL, "-o", out
    )
    assert code == 0, err
    summary = json.loads(stdout)
    assert summary["plan"] == str(out)
    assert summary["duration"] > 0 and summary["coverage"] >= 0.97
    # Bug: the summary read contact_time from a "totals" key the timing report lacks (null).
    assert 0 < summary["contact_time"] < summary["duration"]
    assert summary["samples"] == len(json.loads(out.read_text())["points"])


def test_check_of_a_good_plan_exits_0_and_prints_the_table(planned, capsys):
    code, stdout, err = run(capsys, "check", planned["json"])
    assert code == 0, stdout + err
    lines = stdout.strip().splitlines()
    assert lines[0].split()[:5] == ["check", "value", "limit", "unit", "result"]
    for name in ("contact_distance", "velocity_resampled", "acceleration_resampled", "coverage"):
        row = next(line for line in lines if line.startswith(name + " "))
        assert " pass " in f" {row} ", row
    assert lines[-1].startswith("PASSED")


def test_surface_3m_away_is_unreachable_with_index_and_position(pattern_file, tmp_path, capsys):
    out, csv = tmp_path / "far.json", tmp_path / "far.csv"
    far = surface_file(tmp_path, (3.4, -0.5, 0.65))
    code, stdout, err = run(
        capsys, "plan", pattern_file, "--surface", far, "--tool", TOOL, "-o", out, "--csv", csv
    )
    assert code == 4
    assert stdout == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    m = re.search(r"waypoint (\d+) \(stroke -?\d+\) at \[([-\d.]+), ([-\d.]+), ([-\d.]+)\] m", err)
    assert m, err
    assert float(m.group(2)) > 3.0  # the position is the far waypoint's
    assert not out.exists() and not csv.exists()
    assert list(tmp_path.iterdir()) == [tmp_path / "surface.yaml"]  # no temporary left over


def test_surface_far_left_names_the_shoulder_pan_joint(pattern_file, tmp_path, capsys):
    """Left of the robot (y 0.35-0.50 m) the right arm's shoulder pan hits its limit."""
    out = tmp_path / "left.json"
    left = surface_file(tmp_path, (0.25, 0.35, 0.62))
    code, stdout, err = run(
        capsys, "plan", pattern_file, "--surface", left, "--tool", TOOL, "-o", out
    )
    assert code == 4
    assert len(err.strip().splitlines()) == 1, err
    assert "joint 'r_shoulder_pan_joint' at its limit" in err
    assert re.search(r"waypoint \d+ ", err)
    assert not out.exists()


def test_an_unavoidable_collision_exits_4_naming_the_links(pattern_file, tmp_path, capsys):
    """A 30 cm margin from the table cannot be kept with a 12 cm sponge: one line naming
    the waypoint and the two links, exit 4, nothing written."""
    out = tmp_path / "close.json"
    surface = surface_file(tmp_path, (0.42, -0.40, 0.65))
    code, stdout, err = run(
        capsys,
        "plan",
        pattern_file,
        "--surface",
        surface,
        "--tool",
        TOOL,
        "-o",
        out,
        "--set",
        "ik.collision_margin=0.3",
    )
    assert code == 4, err
    assert stdout == "" and len(err.strip().splitlines()) == 1, err
    assert re.search(r"waypoint \d+ \(stroke -?\d+\): collision: \S+ and table are", err), err
    assert not out.exists()


def test_a_base_over_the_table_is_refused_as_reach_refuses_it(pattern_file, tmp_path, capsys):
    """plan ran into the rest pose inside the table (exit 4) where reach refused the base
    footprint over the table (exit 2): plan now runs reach's check first, same words."""
    table = str(files("planner.examples") / "table.yaml")
    words = []
    for command in ("reach", "plan"):
        out = tmp_path / f"{command}.json"
        argv = ["--surface", table, "--base", "0.5,-0.3,0", "--tool", TOOL, "-o", out]
        code, stdout, err = run(
            capsys, command, *([pattern_file] if command == "plan" else []), *argv
        )
        assert code == 2 and not stdout and not out.exists(), err
        assert len(err.strip().splitlines()) == 1
        assert err.startswith(f"cleanplan {command}: ")
        words.append(err.split(": ", 1)[1])
    assert words[0] == words[1]
    assert (
        "field 'base': base pose [0.5, -0.3, 0.0]: the [0.67, 0.67] m base footprint overlaps"
        in words[1]
    )


def test_check_of_a_plan_with_a_velocity_spike_exits_4(planned, tmp_path, capsys):
    plan = json.loads(planned["json"].read_text())
    names = plan["joint_names"]
    limit = plan["limits"]["velocity"][0]
    k = len(plan["points"]) // 2
    plan["points"][k]["velocities"][0] = 3.0 * limit  # a spike on the shoulder pan
    bad = tmp_path / "spike.json"
    bad.write_text(json.dumps(plan))
    code, stdout, err = run(capsys, "check", bad, "-o", tmp_path / "report.json")
    assert code == 4, stdout + err
    assert stdout.strip().splitlines()[-1].startswith("FAILED")
    report = json.loads((tmp_path / "report.json").read_text())
    failed = {it["name"]: it for it in report["items"] if not it["passed"]}
    assert "velocity_samples" in failed and "fd_velocity" in failed
    assert failed["velocity_samples"]["sample"] == k
    assert names[0] in failed["velocity_samples"]["detail"]


def test_same_plan_command_three_times_gives_identical_bytes(pattern_file, tmp_path, capsys):
    outputs = []
    for i in range(3):
        js, csv = tmp_path / f"p{i}.json", tmp_path / f"p{i}.csv"
        code, _, err = run(
            capsys,
            "plan",
            pattern_file,
            "--surface",
            TRAINING,
            "--tool",
            TOOL,
            "-o",
            js,
            "--csv",
            csv,
        )
        assert code == 0, err
        outputs.append((js.read_bytes(), csv.read_bytes()))
    assert outputs[0] == outputs[1] == outputs[2]


def test_set_timing_parameters_reach_the_plan(pattern_file, planned, tmp_path, capsys):
    """``--set timing.stroke_jerk=false`` gives the time-optimal strokes, not jerk-limited."""
    out = tmp_path / "fast.json"
    code, _, err = run(
        capsys, "plan", pattern_file, "--surface", TRAINING, "--tool", TOOL, "-o", out,
        "--set", "timing.stroke_jerk=false", "--set", "ik.position_margin=0.03",
    )  # fmt: skip
    assert code == 0, err
    fast = json.loads(out.read_text())["report"]["timings"]
    default = json.loads(planned["json"].read_text())["report"]["timings"]
    assert default["jerk_limited"] and not fast["jerk_limited"]
    assert default["proof"]["stroke_jerk_ratio"] <= 1.001 < fast["proof"]["stroke_jerk_ratio"]


@pytest.mark.parametrize(
    "pair, message",
    [
        ("stroke_jerk=true", "GROUP.NAME=VALUE"),
        ("robot.rest=0", "GROUP.NAME=VALUE"),
        ("timing.no_such=1", "unknown timing parameter 'no_such'"),
        ("timing.ramp_window=fast", "cannot parse 'fast'"),
        ("timing.ramp_window=-1", "timing.ramp_window"),
        # --rate sets the sample period; timing.dt was accepted and then replaced by it
        ("timing.dt=0.02", "--set timing.dt: the sample period is set by --rate"),
        ("timing.dt=0.01", "--rate 50 for 0.02 s"),
    ],
)
def test_bad_set_is_a_usage_error_and_writes_nothing(pattern_file, tmp_path, capsys, pair, message):
    out = tmp_path / "plan.json"
    code, _, err = run(
        capsys, "plan", pattern_file, "--surface", TRAINING, "-o", out, "--set", pair
    )
    assert code == 2 and message in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_plan_options_refuse_a_timing_dt_that_is_not_one_over_the_rate():
    from planner.errors import InvalidConfig
    from planner.pipeline import PlanOptions
    from planner.timing import TimingParams

    with pytest.raises(InvalidConfig, match=r"timing\.dt.*not 1 / rate.*rate=50"):
        PlanOptions(timing=TimingParams(dt=0.02))
    assert PlanOptions(rate=50, timing=TimingParams(dt=0.02)).timing.dt == 0.02
    assert PlanOptions(rate=50).timing.dt == TimingParams().dt  # the default: replaced


def test_smooth_flag_turns_the_nlp_on_and_smoothing_set_tunes_it(
    pattern_file, planned, tmp_path, capsys
):
    assert "smoothing" not in json.loads(planned["json"].read_text())["report"]["ik"]
    for extra in (["--smooth"], ["--smooth", "--set", "smoothing.max_iter=1"]):
        out = tmp_path / "smooth.json"
        code, _, err = run(
            capsys, "plan", pattern_file, "--surface", TRAINING, "--tool", TOOL, "-o", out, *extra
        )
        assert code == 0, err
        runs = json.loads(out.read_text())["report"]["ik"]["smoothing"]
        assert runs and all(r["accepted"] == (extra == ["--smooth"]) for r in runs)


def test_a_smoothing_set_without_smooth_does_not_turn_the_nlp_on(pattern_file, tmp_path, capsys):
    """Smoothing is off unless --smooth (README); a smoothing. setting alone ran the NLP."""
    out = tmp_path / "plan.json"
    code, _, err = run(
        capsys, "plan", pattern_file, "--surface", TRAINING, "--tool", TOOL, "-o", out,
        "--set", "smoothing.max_iter=50",
    )  # fmt: skip
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert "--set smoothing.max_iter" in err and "add --smooth" in err
    assert not out.exists()
