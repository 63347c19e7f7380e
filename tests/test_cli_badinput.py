"""Bad input on the command line, one regression test per class found by the fuzz of
issue 9: exit 2 and one line naming the option, file, row or field; nothing left behind."""

from __future__ import annotations

import json
import subprocess
import sys
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from conftest import _sponge_plan_json, sample_pattern
from extraction import InvalidInput, Surface, load_demonstration, save_pattern
from extraction.params import ExtractionParams
from extraction.plain import plain
from planner.batch import load_jobs
from planner.check import CheckTolerances, FiniteDifferenceTolerance
from planner.cli import main
from planner.cli.parser import join_vector_values
from planner.errors import InvalidConfig
from planner.ik import IKParams
from planner.robot import load_robot
from planner.timing import TimingParams

SAMPLES = resources.files("extraction.samples")
SMALL = "size: [0.15, 0.15]\norigin: [0.45, -0.35, 0.65]\nyaw: 0.0\n"


def run(capsys, *argv: str) -> tuple[int, str, str]:
    try:
        code = main(list(argv))
    except SystemExit as exc:  # argparse's own errors
        code = int(exc.code or 0)
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture
def files(tmp_path: Path) -> Path:
    save_pattern(sample_pattern("sponge"), tmp_path / "p.json")
    (tmp_path / "s.yaml").write_text(SMALL)
    (tmp_path / "outdir").mkdir()
    return tmp_path


def one_line_usage(code: int, err: str, *words: str) -> None:
    assert code == 2, err
    assert len(err.strip().splitlines()) == 1, err
    assert "Traceback" not in err and "internal error" not in err, err
    for w in words:
        assert w in err, err


@pytest.mark.parametrize(
    "output,words",
    [
        ("outdir", ["-o/--output", "folder"]),
        ("", ["-o/--output", "empty"]),
        ("/proc/cleanplan-test.csv", ["-o/--output", "/proc"]),
        ("missing/x.csv", ["-o/--output", "does not exist"]),
    ],
)
def test_a_bad_output_path_is_refused_before_work_and_leaves_no_figure(
    files, capsys, output, words, monkeypatch
):
    monkeypatch.chdir(files)
    code, out, err = run(
        capsys, "synthesize", "p.json", "--surface", "s.yaml", "-o", output, "--figure", "f.png"
    )
    one_line_usage(code, err, *words)
    assert out == ""
    assert sorted(p.name for p in files.iterdir()) == ["outdir", "p.json", "s.yaml"]


def test_an_output_equal_to_an_input_or_another_output_is_refused(files, capsys, monkeypatch):
    monkeypatch.chdir(files)
    before = (files / "p.json").read_bytes()
    code, _, err = run(capsys, "synthesize", "p.json", "--surface", "s.yaml", "-o", "p.json")
    one_line_usage(code, err, "-o/--output", "PATTERN")
    assert (files / "p.json").read_bytes() == before
    code, _, err = run(
        capsys, "plan", "p.json", "--surface", "s.yaml", "-o", "a.json", "--csv", "./a.json"
    )
    one_line_usage(code, err, "--csv", "-o/--output")
    assert not (files / "a.json").exists()


def test_an_output_in_a_bag_or_a_robot_files_input_is_refused(files, capsys, monkeypatch):
    """A review overwrote a ROS 1 bag with check --bag r.bag -o r.bag, the storage file or
    metadata.yaml of a ROS 2 bag folder given to extract, score or check, and the SRDF a
    --robot YAML names: only the paths given on the command line were inputs."""
    import yaml

    from planner.robot import find_urdf

    monkeypatch.chdir(files)
    (files / "r.bag").write_bytes(b"#ROSBAG V2.0\n")
    bag = files / "bag"
    bag.mkdir()
    (bag / "metadata.yaml").write_text("rosbag2_bagfile_information: {}\n")
    (bag / "bag_0.db3").write_bytes(b"SQLite format 3\x00")
    ur5 = yaml.safe_load((Path(__file__).resolve().parents[1] / "robots" / "ur5.yaml").read_text())
    for key in ("urdf", "srdf"):
        (files / f"ur5.{key}").write_text(find_urdf(ur5[key], None, key).read_text())
        ur5[key] = f"ur5.{key}"
    (files / "ur5.yaml").write_text(yaml.safe_dump(ur5))
    links = files / "links"  # a bag folder of symlinks into bag/
    links.mkdir()
    for name in ("metadata.yaml", "bag_0.db3"):
        (links / name).symlink_to(bag / name)
    before = {p: p.read_bytes() for p in files.rglob("*") if p.is_file()}
    for argv, words in [
        (["check", "--bag", "links", "-o", "bag/metadata.yaml"], ["links into"]),
        (["check", "--bag", "r.bag", "-o", "r.bag"], ["is the input --bag"]),
        (["check", "--bag", "bag", "-o", "bag/bag_0.db3"], ["is inside the input --bag (bag)"]),
        (["check", "--bag", "bag/metadata.yaml", "-o", "bag/r.json"], ["--bag folder (bag)"]),
        (["extract", "bag", "-o", "bag/metadata.yaml"], ["is inside the input DEMO"]),
        (
            ["score", "bag", "--surface", "s.yaml", "--tool", "sponge", "-o", "bag/x.json"],
            ["(bag)"],
        ),
        (
            ["plan", "p.json", "--surface", "s.yaml", "--robot", "ur5.yaml", "-o", "ur5.srdf"],
            ["is the input --robot's srdf"],
        ),
        (["reach", "--surface", "s.yaml", "--robot", "ur5.yaml", "-o", "./ur5.urdf"], ["urdf"]),
    ]:
        code, _, err = run(capsys, *argv)
        one_line_usage(code, err, "-o/--output", *words)
    assert {p: p.read_bytes() for p in files.rglob("*") if p.is_file()} == before


def test_a_figure_of_unknown_type_is_refused_before_work(files, capsys, monkeypatch):
    monkeypatch.chdir(files)
    code, _, err = run(
        capsys, "synthesize", "p.json", "--surface", "s.yaml", "-o", "o.csv", "--figure", "f.xyz"
    )
    one_line_usage(code, err, "--figure", ".xyz")
    assert not (files / "o.csv").exists()


def test_outputs_are_written_only_when_the_command_succeeds(files, capsys, monkeypatch):
    monkeypatch.chdir(files)
    code, out, err = run(
        capsys, "synthesize", "p.json", "--surface", "s.yaml", "-o", "o.csv", "--figure", "f.png"
    )
    assert code == 0, err
    assert json.loads(out)["path"] == "o.csv"
    assert (files / "f.png").read_bytes()[:4] == b"\x89PNG"
    assert not [p for p in files.iterdir() if p.name.startswith(".")]  # no staged leftovers


@pytest.mark.parametrize(
    "name,data,words",
    [
        ("deep.json", "[" * 100_000 + "]" * 100_000, ["deep.json", "nested"]),
        ("bin.json", b"\x00\xff\xfe", ["bin.json"]),
        ("empty.json", "", ["empty.json"]),
    ],
)
def test_malformed_files_name_the_file(files, capsys, name, data, words):
    path = files / name
    path.write_bytes(data if isinstance(data, bytes) else data.encode())
    for argv in (
        ["synthesize", str(path), "--surface", str(files / "s.yaml"), "-o", str(files / "o.csv")],
        ["check", str(path)],
    ):
        code, _, err = run(capsys, *argv)
        one_line_usage(code, err, *words)


def test_a_surface_normal_that_is_not_unit_is_refused(files, capsys):
    """A file's normal must be unit to NORMAL_NORM_TOLERANCE (then it is normalized)."""
    (files / "n2.yaml").write_text(
        "size: [0.3, 0.2]\norigin: [0.5, -0.2, 0.7]\nnormal: [0, 0, 2]\n"
    )
    (files / "n1.yaml").write_text(
        "size: [0.3, 0.2]\norigin: [0.5, -0.2, 0.7]\nnormal: [0, 0.7071, 0.7071]\n"
    )
    argv = ["synthesize", str(files / "p.json"), "-o", str(files / "o.csv"), "--surface"]
    code, _, err = run(capsys, *argv, str(files / "n2.yaml"))
    one_line_usage(code, err, "n2.yaml", "'normal'", "length 2")
    code, _, err = run(capsys, *argv, str(files / "n1.yaml"))
    assert code == 0, err
    # the check's own reader of --surface took any length from 0.5 (found by a review)
    from planner.checks.expected import read_surface_file

    for bad in ("[0, 0, 2]", "[0, 0, 1.002]", "[0, 0, 0.6]"):
        (files / "n3.yaml").write_text(SMALL + f"normal: {bad}\n")
        with pytest.raises(InvalidConfig, match="length within 0.001 of 1") as info:
            read_surface_file(files / "n3.yaml")
        assert info.value.field == "normal"
    assert read_surface_file(files / "n1.yaml")["normal"] == pytest.approx(
        [0, 0.70711, 0.70711], abs=1e-5
    )


def test_a_wall_normal_along_the_yaw_heading_names_the_fault_and_the_yaw_to_set(files, capsys):
    """normal [-1, 0, 0] with yaw 0 said "normal is horizontal", though horizontal normals
    work with other yaws: the fault is the heading along the normal."""
    wall = "size: [0.3, 0.2]\norigin: [0.9, -0.3, 0.8]\nnormal: [-1, 0, 0]\nyaw: {}\n"
    argv = ["synthesize", str(files / "p.json"), "-o", str(files / "o.csv"), "--surface"]
    (files / "wall.yaml").write_text(wall.format(0))
    code, _, err = run(capsys, *argv, str(files / "wall.yaml"))
    one_line_usage(code, err, "wall.yaml", "'normal'", "along the yaw heading", "yaw: -1.5708")
    assert "horizontal:" not in err
    (files / "wall.yaml").write_text(wall.format(-1.5708))  # the yaw the message suggests
    code, _, err = run(capsys, *argv, str(files / "wall.yaml"))
    assert code == 0, err


@pytest.mark.parametrize(
    "text,field",
    [
        ("size: [true, 0.2]\norigin: [0.5, -0.2, 0.7]\n", "'size'"),
        ("size: [0.3, 0.2]\norigin: [0.5, -0.2, 0.7]\nyaw: 1:30\n", "'yaw'"),  # YAML: 90
        ("size: [0.3, 0.2]\norigin: [0.5, -0.2, 0.7]\nyaw: 1e300\n", "'yaw'"),
        ("size: [0.3, 0.2]\norigin: [0.5, -0.2, 0.7]\nyaw: " + "9" * 5000 + "\n", "number"),
    ],
)
def test_surface_values_a_yaml_reader_would_take(files, capsys, text, field):
    """true read as 1 m, 1:30 read (YAML 1.1) as 90 rad, a yaw of 1e300, an integer of
    5000 digits (over Python's conversion limit: was exit 1)."""
    (files / "odd.yaml").write_text(text)
    code, _, err = run(
        capsys, "synthesize", str(files / "p.json"), "--surface", str(files / "odd.yaml"),
        "-o", str(files / "o.csv"),
    )  # fmt: skip
    one_line_usage(code, err, "odd.yaml", field)


def test_a_repeated_key_is_malformed_yaml(files, capsys, tmp_path):
    """PyYAML keeps the last of two equal keys silently: a surface with size twice was
    read with its second size; a robot file or a jobs file likewise."""
    (files / "twice.yaml").write_text(
        "size: [0.3, 0.2]\norigin: [0.5, -0.2, 0.7]\nsize: [3.0, 2.0]\n"
    )
    code, _, err = run(
        capsys, "synthesize", str(files / "p.json"), "--surface", str(files / "twice.yaml"),
        "-o", str(files / "o.csv"),
    )  # fmt: skip
    one_line_usage(code, err, "twice.yaml", "row 3")
    robot = (resources.files("planner.robots") / "ur5.yaml").read_text()
    (files / "robot.yaml").write_text(robot + "\nname: again\n")
    code, _, err = run(
        capsys, "reach", "--surface", str(files / "s.yaml"), "--robot", str(files / "robot.yaml"),
        "-o", str(files / "r.json"),
    )  # fmt: skip
    one_line_usage(code, err, "robot.yaml")
    (files / "jobs.yaml").write_text("jobs: []\njobs: []\n")
    code, _, err = run(capsys, "batch", str(files / "jobs.yaml"), "-o", str(files / "out"))
    one_line_usage(code, err, "jobs.yaml")
    (files / "big.yaml").write_text("jobs:\n  - id: a\n    rate: " + "9" * 5000 + "\n")
    code, _, err = run(capsys, "batch", str(files / "big.yaml"), "-o", str(files / "out"))
    one_line_usage(code, err, "big.yaml", "unreadable number")  # was exit 1


def test_a_pattern_names_the_training_surface_field(files, capsys):
    import json

    data = json.loads((files / "p.json").read_text())
    data["training_surface"]["origin"] = [0.0, "x", 0.0]
    (files / "bad.json").write_text(json.dumps(data))
    code, _, err = run(
        capsys, "synthesize", str(files / "bad.json"), "--surface", str(files / "s.yaml"),
        "-o", str(files / "o.csv"),
    )  # fmt: skip
    one_line_usage(code, err, "bad.json", "training_surface.origin")


def test_deep_yaml_names_the_file(files, capsys):
    (files / "deep.yaml").write_text("a: " + "[" * 100_000)
    code, _, err = run(
        capsys, "synthesize", str(files / "p.json"), "--surface", str(files / "deep.yaml"),
        "-o", str(files / "o.csv"),
    )  # fmt: skip
    one_line_usage(code, err, "deep.yaml")


@pytest.mark.parametrize(
    "argv,words",
    [
        (
            ["extract", "DEMO", "--set", "centreline_percentile=200"],
            ["--set centreline_percentile"],
        ),
        (["synthesize", "P", "--set", "resample_step=0"], ["--set resample_step"]),
        (["synthesize", "P", "--set", "tiling.resample_step=0"], ["--set resample_step"]),
        (["extract", "DEMO", "--set", "load.min_samples=-1"], ["--set load.min_samples"]),
        (["plan", "P", "--set", "ik.max_iterations=-1"], ["--set ik.max_iterations"]),
        (["plan", "P", "--set", "tiling.max_waypoints=0"], ["--set tiling.max_waypoints"]),
        (["synthesize", "P", "--set", "smoothing=1e9"], ["--set smoothing"]),
        (["plan", "P", "--set", "timing.dt=1e-9"], ["--set timing.dt"]),
        (["plan", "P", "--set", "ik.qp_max_iter=1e9"], ["--set ik.qp_max_iter"]),
        (["plan", "P", "--set", "ik.max_substep=1e-9"], ["--set ik.max_substep"]),
        (["plan", "P", "--set", "ik.seed_rng_seed=-1"], ["--set ik.seed_rng_seed"]),
        (["plan", "P", "--set", "ik.seed_rng_seed=1.5"], ["--set ik.seed_rng_seed"]),
        (["plan", "P", "--base", ""], ["--base"]),
        (["plan", "P", "--bases", ""], ["--bases"]),
        (["plan", "P", "--base", "nan,0,0"], ["--base"]),
        (["reach", "--resolution", "0"], ["resolution"]),
        (["reach", "--resolution", "1e-5"], ["resolution", "2.25e+08"]),
    ],
)
def test_out_of_range_options_name_the_option(files, capsys, argv, words):
    demo, pattern, surface = str(SAMPLES / "sponge.csv"), str(files / "p.json"), "s.yaml"
    argv = [{"DEMO": demo, "P": pattern}.get(a, a) for a in argv]
    argv += ["--surface", str(files / surface), "-o", str(files / "o.json")]
    code, _, err = run(capsys, *argv)
    one_line_usage(code, err, *words)
    assert not (files / "o.json").exists()


def test_negative_vector_values_parse_for_every_vector_option():
    argv = ["plan", "p", "--base", "-0.5,0.3,0", "--bases", "-1,0,0;1,0,0", "--torso", "-0.1"]
    assert join_vector_values(argv) == [
        "plan", "p", "--base=-0.5,0.3,0", "--bases=-1,0,0;1,0,0", "--torso=-0.1",
    ]  # fmt: skip
    assert join_vector_values(["reach", "--base", "--tool"]) == ["reach", "--base", "--tool"]


def test_global_debug_and_argparse_messages(files, capsys):
    code, _, err = run(capsys, "--debug", "check", str(files / "missing.json"))
    assert code == 2 and "Traceback" in err  # --debug before the command is honoured
    code, _, err = run(capsys, "--bogus")
    assert code == 2 and "cleanplan cleanplan" not in err and err.startswith("cleanplan: error")
    code, _, err = run(capsys)
    assert code == 2 and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize(
    "column,value,words",
    [(7, "2", ["contact", "row 5"]), (8, "1.5", ["stroke", "row 5"]), (3, "QZERO", ["row 5"])],
)
def test_path_csv_values_name_the_row_and_column(files, capsys, column, value, words):
    code, _, err = run(
        capsys, "synthesize", str(files / "p.json"), "--surface", str(files / "s.yaml"),
        "-o", str(files / "path.csv"),
    )  # fmt: skip
    assert code == 0, err
    lines = (files / "path.csv").read_text().splitlines()
    cells = lines[4].split(",")
    if value == "QZERO":
        cells[3:7] = ["0", "0", "0", "0"]
    else:
        cells[column] = value
    lines[4] = ",".join(cells)
    (files / "bad.csv").write_text("\n".join(lines) + "\n")
    code, _, err = run(
        capsys,
        "score",
        str(files / "bad.csv"),
        "--surface",
        str(files / "s.yaml"),
        "--tool",
        "sponge",
    )
    one_line_usage(code, err, "bad.csv", *words)


@pytest.mark.parametrize("urdf", ["", '<robot name="x"><link name='])
def test_a_plan_naming_a_malformed_urdf_is_one_line_without_pinocchio_noise(tmp_path, urdf):
    """In a subprocess: Pinocchio's parser would write to the process's stderr itself."""
    (tmp_path / "bad.urdf").write_text(urdf)
    plan = json.loads(_sponge_plan_json())
    plan["robot"]["urdf"] = "bad.urdf"
    (tmp_path / "plan.json").write_text(json.dumps(plan))
    proc = subprocess.run(
        [sys.executable, "-m", "planner.cli", "check", str(tmp_path / "plan.json")],
        capture_output=True,
        text=True,
        timeout=300,
    )
    one_line_usage(proc.returncode, proc.stderr, "bad.urdf")
    assert "XML_ERROR" not in proc.stderr


@pytest.mark.parametrize("scheduler", ["not an address", "tcp://127.0.0.1:1"])
def test_a_bad_scheduler_is_exit_2_and_leaves_no_folder(files, capsys, scheduler):
    (files / "jobs.yaml").write_text(
        "jobs:\n  - {id: a, pattern: p.json, surfaces: [s.yaml], tool: sponge}\n"
    )
    out = files / "results"
    code, _, err = run(
        capsys, "batch", str(files / "jobs.yaml"), "-o", str(out), "--scheduler", scheduler
    )
    one_line_usage(code, err, "scheduler")
    assert not out.exists()


def test_the_job_field_robot_takes_a_bundled_name(files):
    (files / "jobs.yaml").write_text(
        "jobs:\n  - {id: a, pattern: p.json, surfaces: [s.yaml], robot: ur5}\n"
    )
    (job,) = load_jobs(files / "jobs.yaml")
    assert job.robot is not None and job.robot.name == "ur5.yaml" and job.robot.is_file()


def test_an_unknown_robot_name_in_a_jobs_file_lists_the_bundled_ones_as_plan_does(files, capsys):
    (files / "jobs.yaml").write_text(
        "jobs:\n  - {id: a, pattern: p.json, surfaces: [s.yaml], robot: pr3}\n"
    )
    code, _, batch_err = run(capsys, "batch", str(files / "jobs.yaml"), "-o", str(files / "r"))
    one_line_usage(code, batch_err, "job 'a', field 'robot'", "bundled: panda, pr2, ur5")
    code, _, plan_err = run(
        capsys, "plan", str(files / "p.json"), "--surface", str(files / "s.yaml"),
        "--robot", "pr3", "-o", str(files / "o.json"),
    )  # fmt: skip
    one_line_usage(code, plan_err)
    assert batch_err.split("field 'robot': ")[1] == plan_err.split("field 'robot': ")[1]
    assert not (files / "r").exists()


def test_an_unreachable_surface_says_what_is_reachable_and_what_to_run(tmp_path, capsys):
    large = resources.files("planner.examples") / "large-table.yaml"
    save_pattern(sample_pattern("scrubber"), tmp_path / "p.json")
    code, _, err = run(
        capsys, "plan", str(tmp_path / "p.json"), "--surface", str(large), "--tool", "scrubber",
        "-o", str(tmp_path / "plan.json"),
    )  # fmt: skip
    assert code == 4, err
    assert len(err.strip().splitlines()) == 1
    assert "% of the surface is in reach" in err
    assert "cleanplan reach --surface" in err and "--bases auto" in err
    assert "--robot" not in err
    assert not (tmp_path / "plan.json").exists()


def test_the_reach_hint_names_the_robot_and_base_the_plan_used(tmp_path, capsys):
    """The hint's reach command left out ``--robot``: run as printed, it mapped the PR2
    (8 % in reach) for an xArm plan (61 %)."""
    save_pattern(sample_pattern("scrubber"), tmp_path / "p.json")
    (tmp_path / "far.yaml").write_text("size: [0.3, 0.3]\norigin: [0.5, 0.4, 0.0]\n")
    code, _, err = run(
        capsys, "plan", str(tmp_path / "p.json"), "--surface", str(tmp_path / "far.yaml"),
        "--robot", "panda", "--base", "0,0,0.1", "--tool", "scrubber",
        "-o", str(tmp_path / "plan.json"),
    )  # fmt: skip
    assert code == 4, err
    assert "cleanplan reach --surface" in err
    assert "--robot panda --base 0,0,0.1 --tool scrubber" in err


@pytest.mark.parametrize(
    "argv,words",
    [
        (["demo", "-o", ""], ["-o/--output", "empty"]),
        (["demo", "-o", "FILE"], ["-o/--output", "is a file"]),
        (["batch", "JOBS", "-o", "FILE"], ["-o/--output", "is a file"]),
        (["plan", "P", "--surface", "S", "--tool", "", "-o", "x.json"], ["--tool", "empty"]),
    ],
)
def test_empty_values_and_folder_outputs_name_the_option(files, capsys, argv, words):
    (files / "afile").write_text("x")
    (files / "jobs.yaml").write_text("jobs:\n  - {id: a, pattern: p.json, surfaces: [s.yaml]}\n")
    names = {"FILE": "afile", "JOBS": "jobs.yaml", "P": "p.json", "S": "s.yaml"}
    argv = [str(files / names[a]) if a in names else a for a in argv]
    code, _, err = run(capsys, *argv)
    one_line_usage(code, err, *words)
    assert sorted(p.name for p in files.iterdir()) == [
        "afile",
        "jobs.yaml",
        "outdir",
        "p.json",
        "s.yaml",
    ]


def test_a_base_pose_on_the_table_is_written_in_plain_numbers(files, capsys):
    table = resources.files("planner.examples") / "table.yaml"
    code, _, err = run(
        capsys, "reach", "--surface", str(table), "--base", "0.5,-0.3,0",
        "-o", str(files / "reach.json"),
    )  # fmt: skip
    one_line_usage(code, err, "base pose [0.5, -0.3, 0.0]", "[0.67, 0.67] m")
    assert "np.float64" not in err


@pytest.mark.parametrize(
    "make",
    [
        lambda: Surface(size=(np.float64(-1.0), np.float64(2.0)), origin=(0, 0, 0)),
        lambda: Surface(size=(1, 1), origin=np.array([0.0, np.nan, 0.0])),
        lambda: CheckTolerances(tilt=np.float64(9.0)),
        lambda: CheckTolerances(fd_velocity=FiniteDifferenceTolerance(np.float64(2.0), 2.0)),
        lambda: TimingParams(dt=np.float64(-1.0)),
        lambda: IKParams(qp_max_iter=np.int64(10**9)),
        lambda: ExtractionParams(centreline_percentile=np.float64(200.0)),
        lambda: load_robot(None, base_pose=[np.float64(0.1), "x", np.float64(0.0)]),
    ],
)
def test_numpy_values_in_messages_are_plain_numbers(make):
    with pytest.raises((InvalidConfig, InvalidInput)) as err:
        make()
    message = str(err.value)
    assert "np.float64" not in message and "np.int64" not in message and "array(" not in message


def test_plain_writes_numbers_as_python_does():
    assert plain(np.array([0.5, -0.3, 0.0])) == "[0.5, -0.3, 0.0]"
    assert plain((np.float64(1.25), [np.int64(2), 3])) == "[1.25, [2, 3]]"
    assert plain("abc") == "'abc'" and plain(None) == "None"


@pytest.mark.parametrize(
    "limit,words",
    [
        ("5", ["fine re-sampling", "170 intermediate points", "max_waypoints = 5 allows"]),
        ("10", ["516 intermediate points", "the 200 (20 per waypoint", "max_waypoints = 10"]),
        ("100", ["192 waypoints, more than max_waypoints = 100 allows"]),
    ],
)
def test_too_many_waypoints_names_the_limit_the_user_set(files, capsys, limit, words):
    for name in ("max_waypoints", "tiling.max_waypoints"):
        code, _, err = run(
            capsys, "synthesize", str(files / "p.json"), "--surface", str(files / "s.yaml"),
            "--set", f"{name}={limit}", "-o", str(files / "o.csv"),
        )  # fmt: skip
        one_line_usage(code, err, "field 'tiling.max_waypoints'", *words)


def test_a_surface_file_given_as_a_robot_names_the_missing_required_keys(files, capsys):
    table = str(resources.files("planner.examples") / "table.yaml")
    code, _, err = run(
        capsys, "plan", str(files / "p.json"), "--surface", str(files / "s.yaml"),
        "--robot", table, "-o", str(files / "o.json"),
    )  # fmt: skip
    one_line_usage(code, err, "field 'urdf'", "not a robot file: missing required key(s) urdf,")
    assert err.index("missing required") < err.index("unknown key(s) origin, size, yaw")
    (files / "half.yaml").write_text("urdf: x.urdf\nsrdf: x.srdf\n")
    code, _, err = run(
        capsys, "plan", str(files / "p.json"), "--surface", str(files / "s.yaml"),
        "--robot", str(files / "half.yaml"), "-o", str(files / "o.json"),
    )  # fmt: skip
    one_line_usage(code, err, "field 'arm_joints': missing required key(s) arm_joints, tool")
    assert "not a robot file" not in err


def test_the_check_names_the_missing_required_keys_of_a_robot_file(files, capsys):
    table = str(resources.files("planner.examples") / "table.yaml")
    (files / "plan.json").write_text(_sponge_plan_json())
    code, _, err = run(capsys, "check", str(files / "plan.json"), "--robot", table)
    one_line_usage(code, err, "field 'urdf'", "not a robot file: missing required key(s) urdf,")


@pytest.mark.parametrize("command", ["plan", "check"])
def test_a_surface_file_says_which_keys_are_required_and_which_optional(files, capsys, command):
    (files / "plan.json").write_text(_sponge_plan_json())
    (files / "no-size.yaml").write_text("origin: [0, 0, 0]\nextra: 1\n")
    first = str(files / ("p.json" if command == "plan" else "plan.json"))
    tail = ["-o", str(files / "o.json")] if command == "plan" else []
    keys = "required: size, origin; optional: yaw, normal"
    for surface, words in (
        (str(SAMPLES / "sponge.csv"), ["sponge.csv", "expected a mapping of surface keys", keys]),
        (str(files / "no-size.yaml"), ["field 'size': missing required key(s) size", keys]),
    ):
        code, _, err = run(capsys, command, first, "--surface", surface, *tail)
        one_line_usage(code, err, *words)


@pytest.mark.parametrize("command", ["extract", "score", "score-path"])
def test_a_topic_with_a_csv_is_refused(files, capsys, command):
    demo = str(SAMPLES / "sponge.csv")
    if command == "score-path":
        code, _, err = run(
            capsys, "synthesize", str(files / "p.json"), "--surface", str(files / "s.yaml"),
            "-o", str(files / "path.csv"),
        )  # fmt: skip
        assert code == 0, err
        demo = str(files / "path.csv")
    argv = {
        "extract": ["extract", demo, "-o", str(files / "o.json")],
        "score": ["score", demo, "--surface", str(files / "s.yaml"), "--tool", "sponge"],
        "score-path": ["score", demo, "--surface", str(files / "s.yaml"), "--tool", "sponge"],
    }[command]
    code, out, err = run(capsys, *argv, "--topic", "/pose")
    one_line_usage(code, err, "--topic applies to bags only", ".csv")
    assert out == "" and not (files / "o.json").exists()


def test_a_topic_with_a_csv_demo_in_a_jobs_file_or_the_loader_is_refused(files):
    (files / "jobs.yaml").write_text(
        f"jobs:\n  - {{id: a, demo: {SAMPLES / 'sponge.csv'}, topic: /pose, surfaces: [s.yaml]}}\n"
    )
    with pytest.raises(InvalidConfig, match="field 'topic': applies to bags only"):
        load_jobs(files / "jobs.yaml")
    with pytest.raises(InvalidInput, match="field 'topic'"):
        load_demonstration(SAMPLES / "sponge.csv", topic="/pose")


def test_a_default_topic_reaches_only_the_bag_demos_of_a_jobs_file(files):
    (files / "rec").mkdir()  # a ROS 2 bag folder (not opened while the file is validated)
    (files / "jobs.yaml").write_text(
        "defaults: {topic: /pose}\n"
        "jobs:\n"
        f"  - {{id: csv, demo: {SAMPLES / 'sponge.csv'}, surfaces: [s.yaml]}}\n"
        "  - {id: bag, demo: rec, surfaces: [s.yaml]}\n"
        "  - {id: own, demo: rec, topic: /other, surfaces: [s.yaml]}\n"
        "matrix:\n"
        "  base: {id: m, surfaces: [s.yaml]}\n"
        f"  demo: [{SAMPLES / 'sponge.csv'}, rec]\n"
    )
    topics = {job.id: job.topic for job in load_jobs(files / "jobs.yaml")}
    assert topics == {
        "csv": None,
        "bag": "/pose",
        "own": "/other",
        "m-sponge": None,
        "m-rec": "/pose",
    }
    # a topic the job (or its matrix) gives itself still conflicts with a CSV demo
    (files / "jobs.yaml").write_text(
        "defaults: {topic: /pose}\n"
        "matrix:\n"
        "  base: {id: m, topic: /pose, surfaces: [s.yaml]}\n"
        f"  demo: [{SAMPLES / 'sponge.csv'}]\n"
    )
    with pytest.raises(InvalidConfig, match="field 'topic': applies to bags only"):
        load_jobs(files / "jobs.yaml")


def test_extract_with_a_flipped_normal_names_the_surface_file(tmp_path, capsys):
    training = (SAMPLES / "training.yaml").read_text()
    flipped = tmp_path / "down.yaml"
    flipped.write_text(training.rstrip("\n") + "\nnormal: [0.0, 0.0, -1.0]\n")
    out = tmp_path / "p.json"
    code, _, err = run(
        capsys, "extract", str(SAMPLES / "sponge.csv"), "--surface", str(flipped), "-o", str(out)
    )
    assert code == 2 and not out.exists()
    assert err.count("\n") == 1
    assert f"{flipped}, field 'normal': the demonstration lies on the training surface's" in err


@pytest.mark.parametrize("existed", [False, True])
def test_a_failed_demo_leaves_no_folder_of_its_own(tmp_path, capsys, monkeypatch, existed):
    """A full disk while the demo writes: the folder it made is removed (before: an empty
    or partial folder was left); a folder that was there before is kept."""
    import errno

    import planner.demo

    def full(*_args, **_kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(planner.demo, "save_pattern", full)
    out = tmp_path / "d"
    if existed:  # an earlier demo's folder (another one is refused before any work)
        out.mkdir()
        (out / "summary.md").write_text("# cleanplan demo: sponge on the pr2\n")
        (out / "mine.txt").write_text("keep\n")
    code, _, err = run(capsys, "demo", "-o", str(out))
    assert code == 2 and "No space left on device" in err.strip().splitlines()[-1]
    assert out.exists() == existed
    if existed:
        assert (out / "mine.txt").read_text() == "keep\n"


def test_numbers_with_an_exponent_are_numbers_in_a_surface_file_and_text_elsewhere():
    """PyYAML reads YAML 1.1, where 1e9 and 1.0e9 are strings (a float needs a dot and a
    signed exponent): 'origin: [1.0e9, 0, 0.65]' was "expected numbers, got ['1.0e9', ...]"
    (found by a review). A surface file takes them as numbers; everywhere else they stay
    the text written (reading them as floats made a job id 1e3 '1000.0': a re-review)."""
    from extraction import Surface
    from extraction.io_yaml import ExponentNumber, load_yaml

    data = load_yaml("a: [1e9, 1.0e9, 5E-3, -2e+3, .5e1, 1.0e+9, 10, 0x10, 1e, 1.5]\nid: 1e3\n")
    assert data["a"][:6] == ["1e9", "1.0e9", "5E-3", "-2e+3", ".5e1", 1e9]
    assert data["a"][6:] == [10, 16, "1e", 1.5] and data["id"] == "1e3"
    assert isinstance(data["a"][0], ExponentNumber) and not isinstance(data["a"][8], ExponentNumber)
    text = "size: [3e-1, 2E-1]\norigin: [4e-1, 0, 7e-1]\nyaw: 1e-1\n"
    surface = Surface.from_dict(load_yaml(text))
    assert surface.size == (0.3, 0.2) and surface.origin == (0.4, 0.0, 0.7) and surface.yaw == 0.1
    with pytest.raises(InvalidInput, match="expected numbers"):  # quoted: text
        Surface.from_dict(load_yaml('size: ["3e-1", 0.2]\norigin: [0.4, 0, 0.7]\n'))


@pytest.mark.parametrize(
    "argv,words",
    [
        (
            ["reach", "--surface", "s.yaml", "-o", "r.json", "--base", "0,0,90"],
            ["'base'"],
        ),
        (
            ["plan", "p.json", "--surface", "s.yaml", "-o", "p2.json", "--base", "0,0,90"],
            ["--base"],
        ),
        (
            ["plan", "p.json", "--surface", "s.yaml", "-o", "p2.json", "--bases", "0,0,0;1,0,180"],
            [],
        ),
    ],
)
def test_a_base_yaw_of_more_than_a_turn_is_taken_for_degrees(files, capsys, argv, words):
    """--base 0,0,90 planned at 90 rad (found by a review on other arms); a surface's yaw
    of more than a turn was refused, so the two now agree (MAX_YAW)."""
    monkeypatch = pytest.MonkeyPatch()
    monkeypatch.chdir(files)
    try:
        code, _, err = run(capsys, *argv)
    finally:
        monkeypatch.undo()
    one_line_usage(code, err, "more than a turn", "degrees is", *words)


def test_a_surface_yaw_of_a_turn_rounded_up_is_a_turn(files, capsys):
    """yaw: 6.2832 (2 pi to 4 decimals) was refused as more than a turn, with the advice
    "(YAML reads 1:30 as 90)"; 370 is refused as degrees."""
    from extraction.surface import MAX_YAW, load_surface

    for yaw in (6.2832, -6.2832, MAX_YAW):
        (files / "y.yaml").write_text(SMALL.replace("yaw: 0.0", f"yaw: {yaw!r}"))
        assert load_surface(files / "y.yaml").yaw == yaw
    (files / "y.yaml").write_text(SMALL.replace("yaw: 0.0", "yaw: 370"))
    code, _, err = run(capsys, "reach", "--surface", str(files / "y.yaml"), "-o", "x.json")
    one_line_usage(code, err, "y.yaml", "'yaw'", "370 degrees is 6.4577 rad")


def test_an_unreadable_or_folder_input_is_named_as_such(files, capsys):
    """A folder or an unreadable file given as PATTERN was "not valid JSON: [Errno 21] Is a
    directory"; a surface, robot or tools file quoted the whole OSError with its path."""
    import errno

    from extraction.io_read import unreadable

    (files / "folder.json").mkdir()
    code, _, err = run(capsys, "plan", str(files / "folder.json"), "--surface", "s.yaml", "-o", "x")
    one_line_usage(code, err, "folder.json: is a folder, not a file")
    pattern = str(files / "p.json")
    code, _, err = run(capsys, "synthesize", pattern, "--surface", str(files), "-o", "x.csv")
    one_line_usage(code, err, f"{files}: is a folder, not a file")
    denied = PermissionError(errno.EACCES, "Permission denied", "noread.yaml")
    assert unreadable(denied) == "cannot read: Permission denied"


def test_demo_into_a_folder_of_other_files_is_refused_before_any_work(tmp_path, capsys):
    """demo -o EXISTING replaced a user's pattern.json and summary.md without a word
    (found by a review); a new, an empty or an earlier demo's folder is written."""
    from planner.demo import DEMO_MARKER, SUMMARY_TITLE, require_demo_folder

    out = tmp_path / "mine"
    out.mkdir()
    (out / "pattern.json").write_text("my notes\n")
    (out / "summary.md").write_text("keep\n")
    code, out_text, err = run(capsys, "demo", "-o", str(out))
    one_line_usage(code, err, str(out), "not an earlier demo's", "new or empty folder")
    assert out_text == "" and (out / "pattern.json").read_text() == "my notes\n"
    assert sorted(p.name for p in out.iterdir()) == ["pattern.json", "summary.md"]
    require_demo_folder(tmp_path / "new")
    (tmp_path / "empty").mkdir()
    require_demo_folder(tmp_path / "empty")
    (tmp_path / "empty" / ".gitkeep").write_text("")
    require_demo_folder(tmp_path / "empty")
    # an interrupted demo's folder (no summary.md yet) is its own, not the user's
    (tmp_path / "cut").mkdir()
    (tmp_path / "cut" / "pattern.json").write_text("{}")
    (tmp_path / "cut" / DEMO_MARKER).write_text("written by cleanplan demo\n")
    require_demo_folder(tmp_path / "cut")
    (out / "summary.md").write_text(SUMMARY_TITLE + "sponge on the pr2\n")
    require_demo_folder(out)


def test_a_surface_the_map_reaches_whole_gets_no_advice_to_run_the_map(files, capsys):
    """The Panda beside its base: the reach map reaches 100 % of the surface, the tracking
    does not (panda_joint4 at its limit); the advice was to run 'cleanplan reach' to see
    which part is out of reach (found by a review)."""
    (files / "near.yaml").write_text("size: [0.5, 0.8]\norigin: [0.2, -0.4, 0.0]\n")
    argv = ["plan", str(files / "p.json"), "--surface", str(files / "near.yaml")]
    code, _, err = run(capsys, *argv, "--robot", "panda", "-o", str(files / "x.json"))
    assert code == 4 and len(err.strip().splitlines()) == 1, err
    assert "100 % of the surface is in reach from this base" in err
    assert "but the tracking along the strokes is not" in err and "cleanplan reach" not in err


def test_a_velocity_bound_on_a_surface_half_out_of_reach_also_gives_the_reach(files, capsys):
    """The Panda on a 0.35 x 0.5 m surface starting 0.71 m out: the first waypoint fails at
    the tracking's velocity bound (4.4x), and the message advised a slower
    ik.reference_speed only; with it the plan then said 24 % in reach (found by a review)."""
    (files / "far.yaml").write_text("size: [0.35, 0.5]\norigin: [0.71, -0.2, 0.0]\n")
    argv = ["plan", str(files / "p.json"), "--surface", str(files / "far.yaml")]
    code, _, err = run(capsys, *argv, "--robot", "panda", "-o", str(files / "x.json"))
    assert code == 4 and len(err.strip().splitlines()) == 1, err
    assert "at its velocity bound" in err and "ik.reference_speed=" in err
    assert "the waypoint may be out of reach rather than too fast: 24 % of the surface" in err


def test_a_robot_file_too_deep_to_read_is_refused_by_its_reader_not_the_output_check(files, capsys):
    """The output check reads a --robot YAML for the URDF and SRDF it names; a YAML nested
    too deeply for the reader made it an internal error, RecursionError (the fuzz, case
    277), before the robot file's own one-line refusal."""
    from planner.cli.files import input_files

    deep = files / "deep.yaml"
    deep.write_text("[" * 5000 + "]" * 5000 + "\n")
    assert input_files("--robot", deep) == [("--robot", deep)]
    surface, out = str(files / "s.yaml"), str(files / "r.json")
    code, _, err = run(capsys, "reach", "--surface", surface, "--robot", str(deep), "-o", out)
    one_line_usage(code, err, "deep.yaml")


def test_the_bundled_robot_and_tools_files_and_a_symlinked_robots_files_are_inputs(tmp_path):
    """An output given as the default robot's URDF, a bundled robot YAML or tools.yaml was
    written over it, breaking every later run; a symlinked robot YAML's relative URDF and
    SRDF were looked up beside the link, not where the loader reads them (found by a
    re-review). Judged without running a command (a miss would write over them)."""
    import argparse
    from importlib import resources

    import yaml

    from planner.cli.files import _bundled_inputs, input_files
    from planner.robot import find_urdf

    shipped = Path(str(resources.files("planner.robots")))
    for robot, name in ((None, "pr2"), ("panda", "panda"), ("ur5", "ur5")):
        found = set(_bundled_inputs(argparse.Namespace(robot=robot)).values())
        data = yaml.safe_load((shipped / f"{name}.yaml").read_text())
        expected = {find_urdf(data[k], None, k) for k in ("urdf", "srdf")}
        assert {shipped / f"{name}.yaml", shipped / "tools.yaml", *expected} <= found, name
    assert set(_bundled_inputs(argparse.Namespace())) == {"the bundled tools.yaml"}
    real = tmp_path / "real"
    real.mkdir()
    (real / "r.urdf").write_text("<robot/>")
    (real / "r.srdf").write_text("<robot/>")
    (real / "r.yaml").write_text("urdf: r.urdf\nsrdf: r.srdf\n")
    (tmp_path / "link").mkdir()
    (tmp_path / "link" / "r.yaml").symlink_to(real / "r.yaml")
    files = dict(input_files("--robot", tmp_path / "link" / "r.yaml"))
    assert files["--robot's urdf"] == real / "r.urdf" and files["--robot's srdf"] == real / "r.srdf"


def test_a_device_output_folder_and_a_ros1_bag_name_are_named_for_what_they_are(files, capsys):
    """batch -o /dev/full said "is a file"; export --ros1-bag x.json named no option
    (found by a review of file safety)."""
    code, _, err = run(capsys, "batch", str(files / "jobs.yaml"), "-o", "/dev/full")
    one_line_usage(code, err, "/dev/full: is not a folder (a device, FIFO or socket)")
    plan = files / "plan.json"
    plan.write_text(_sponge_plan_json())
    code, _, err = run(capsys, "export", str(plan), "--ros1-bag", str(files / "x.json"))
    one_line_usage(code, err, "--ros1-bag", "ends in .bag")
