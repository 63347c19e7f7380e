"""The command line: exit codes, stdout discipline, atomic outputs, --help examples."""

from __future__ import annotations

import json
from importlib.resources import files
from pathlib import Path

import numpy as np
import pytest
import yaml

from extraction import load_pattern, load_surface
from extraction.demonstration import Demonstration, save_demonstration_csv
from planner.cli import build_parser, main

SAMPLES = files("extraction.samples")
TRAINING = str(SAMPLES / "training.yaml")


def sample(tool: str) -> str:
    return str(SAMPLES / f"{tool}.csv")


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize(
    "command", ["extract", "synthesize", "score", "plan", "check", "batch", "reach", "demo", "view"]
)
def test_every_command_help_shows_an_example(command, capsys):
    with pytest.raises(SystemExit) as exc:
        build_parser().parse_args([command, "--help"])
    assert exc.value.code == 0
    assert "example:" in capsys.readouterr().out


def test_extract_synthesize_score_chain(tmp_path, capsys):
    pattern = tmp_path / "p.json"
    code, out, err = run(
        capsys,
        "extract",
        sample("scrubber"),
        "--surface",
        TRAINING,
        "-o",
        str(pattern),
        "--figure",
        str(tmp_path / "x.png"),
    )
    assert code == 0, err
    summary = json.loads(out)
    assert summary["tool_class"] == "omnidirectional"
    assert json.loads(pattern.read_text())["format"] == "cleanplan.pattern/1"
    assert (tmp_path / "x.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

    path = tmp_path / "path.csv"
    code, out, err = run(
        capsys,
        "synthesize",
        str(pattern),
        "--surface",
        TRAINING,
        "--tool",
        "scrubber",
        "-o",
        str(path),
        "--figure",
        str(tmp_path / "s.png"),
    )
    assert code == 0, err
    assert json.loads(out)["strokes"] >= 1
    assert path.read_text().splitlines()[0] == "x,y,z,qx,qy,qz,qw,contact,stroke"

    code, out, err = run(
        capsys,
        "score",
        str(path),
        "--surface",
        TRAINING,
        "--tool",
        "scrubber",
        "-o",
        str(tmp_path / "score.json"),
        "--figure",
        str(tmp_path / "c.png"),
    )
    assert code == 0, err
    score = json.loads(out)
    assert score["kind"] == "path" and score["coverage"] >= 0.97
    assert json.loads((tmp_path / "score.json").read_text())["grid_score"] == score["grid_score"]
    # the same path scored on the same table 1 m higher: its contact points are not on it
    high = yaml.safe_load(Path(TRAINING).read_text())
    high["origin"][2] += 1.0
    (tmp_path / "high.yaml").write_text(yaml.safe_dump(high))
    code, out, err = run(
        capsys, "score", str(path), "--surface", str(tmp_path / "high.yaml"), "--tool", "scrubber"
    )
    assert code == 0, err
    assert json.loads(out)["coverage"] == 0.0 and json.loads(out)["contact_samples"] == 0

    code, out, err = run(
        capsys, "score", sample("scrubber"), "--surface", TRAINING, "--tool", "scrubber"
    )
    assert code == 0, err
    assert json.loads(out)["kind"] == "demonstration"


def test_missing_file_is_exit_2_one_line_no_output(tmp_path, capsys):
    out_file = tmp_path / "p.json"
    code, out, err = run(capsys, "extract", str(tmp_path / "nope.csv"), "-o", str(out_file))
    assert code == 2
    assert out == ""
    assert len(err.strip().splitlines()) == 1 and "nope.csv" in err
    assert not out_file.exists()
    assert list(tmp_path.iterdir()) == []


def test_rejected_demonstration_is_exit_3_and_writes_nothing(tmp_path, capsys):
    # one continuous stroke, never lifted: fewer than two strokes
    t = np.arange(0, 10, 0.01)
    pos = np.column_stack([0.5 + 0.0 * t, -0.5 + 0.03 * t, 0.65 + 0.0 * t])
    quat = np.tile([0.0, 0.0, 0.0, 1.0], (t.size, 1))
    demo_file = tmp_path / "flat.csv"
    save_demonstration_csv(Demonstration(t, pos, quat), demo_file)
    out_file = tmp_path / "p.json"
    code, out, err = run(
        capsys, "extract", str(demo_file), "--surface", TRAINING, "-o", str(out_file)
    )
    assert code == 3, err
    assert out == ""
    assert len(err.strip().splitlines()) == 1
    assert not out_file.exists()


def test_bad_surface_is_exit_2_naming_the_field(tmp_path, capsys):
    bad = tmp_path / "s.yaml"
    bad.write_text("size: [0.4]\norigin: [0, 0, 0]\n")
    code, _, err = run(
        capsys, "extract", sample("sweeper"), "--surface", str(bad), "-o", str(tmp_path / "p.json")
    )
    assert code == 2
    assert "size" in err and str(bad) in err


def test_unknown_set_parameter_is_a_usage_error(tmp_path, capsys):
    code, _, err = run(
        capsys,
        "extract",
        sample("sweeper"),
        "--surface",
        TRAINING,
        "-o",
        str(tmp_path / "p.json"),
        "--set",
        "no_such=1",
    )
    assert code == 2 and "no_such" in err


def test_set_parameter_reaches_the_pattern(tmp_path, capsys):
    out_file = tmp_path / "p.json"
    code, _, err = run(
        capsys,
        "extract",
        sample("sweeper"),
        "--surface",
        TRAINING,
        "-o",
        str(out_file),
        "--set",
        "middle_fraction=0.4",
    )
    assert code == 0, err
    assert json.loads(out_file.read_text())["parameters"]["middle_fraction"] == pytest.approx(0.4)


def test_outputs_are_byte_identical_across_runs(tmp_path, capsys):
    outs = []
    for k in range(2):
        p = tmp_path / f"p{k}.json"
        c = tmp_path / f"c{k}.csv"
        assert run(capsys, "extract", sample("sponge"), "--surface", TRAINING, "-o", str(p))[0] == 0
        assert run(capsys, "synthesize", str(p), "--surface", TRAINING, "-o", str(c))[0] == 0
        outs.append((p.read_bytes(), c.read_bytes()))
    assert outs[0] == outs[1]


@pytest.fixture(scope="module")
def sponge_pattern(tmp_path_factory) -> str:
    """The sponge sample's pattern (omni-directional), as a pattern JSON file."""
    path = tmp_path_factory.mktemp("sponge") / "sponge.pattern.json"
    assert main(["extract", sample("sponge"), "--surface", TRAINING, "-o", str(path)]) == 0
    return str(path)


def test_synthesize_tiles_as_plan_does_so_the_path_scored_is_the_path_planned(
    sponge_pattern, tmp_path, capsys, monkeypatch
):
    """Without --tool, synthesize took no footprint (5 strokes / 945 waypoints on
    examples/table.yaml) where plan tiles for its default tool, the sponge, with the
    footprint it can count on (4 strokes / 756 waypoints)."""
    import planner.pipeline as pipeline
    from planner.path import load_path

    table = str(files("planner.examples") / "table.yaml")
    tiled = {}

    class Tiled(Exception):
        pass

    def stop(path, surface, tool, options, **kwargs):
        tiled["path"], tiled["tool"] = path, tool.name
        raise Tiled

    monkeypatch.setattr(pipeline, "plan_path", stop)
    with pytest.raises(Tiled):
        pipeline.plan_pattern(load_pattern(sponge_pattern), load_surface(table))
    assert tiled["tool"] == "sponge"
    for extra in ([], ["--tool", "sponge"]):
        out = tmp_path / "path.csv"
        code, stdout, err = run(
            capsys, "synthesize", sponge_pattern, "--surface", table, "-o", str(out), *extra
        )
        assert code == 0, err
        path = load_path(out)
        assert json.loads(stdout)["strokes"] == tiled["path"].n_strokes == 4
        assert len(path) == len(tiled["path"]) == 756
        np.testing.assert_allclose(path.position, tiled["path"].position, atol=1e-9)
        assert np.array_equal(path.contact, tiled["path"].contact)


def test_synthesize_refuses_a_uni_directional_tool_for_an_omni_directional_pattern(
    sponge_pattern, tmp_path, capsys
):
    """as plan does (exit 2, the same message); synthesize tiled it and exited 0."""
    messages = []
    for command in ("synthesize", "plan"):
        out = tmp_path / f"{command}.out"
        code, stdout, err = run(
            capsys, command, sponge_pattern, "--surface", TRAINING, "--tool", "sweeper",
            "-o", str(out),
        )  # fmt: skip
        assert code == 2 and not stdout and not out.exists(), err
        assert len(err.strip().splitlines()) == 1
        messages.append(err.split(": ", 1)[1])
    assert messages[0] == messages[1]
    assert "tool 'sweeper' is uni-directional but the pattern is omni-directional" in messages[0]


def test_no_command_is_a_usage_error(capsys):
    assert main([]) == 2


def test_pattern_file_missing_key_is_exit_2(tmp_path, capsys):
    bad = tmp_path / "p.json"
    bad.write_text(json.dumps({"format": "cleanplan.pattern/1"}))
    code, _, err = run(
        capsys, "synthesize", str(bad), "--surface", TRAINING, "-o", str(tmp_path / "x.csv")
    )
    assert code == 2 and "tool_class" in err
    assert not (tmp_path / "x.csv").exists()


def test_sample_files_exist():
    for tool in ("sweeper", "squeegee", "lint_roller", "duster", "sponge", "scrubber"):
        assert Path(sample(tool)).stat().st_size > 1000


def _rejected_cases(tmp_path):
    """(demo CSV, surface YAML, extra CLI args) for each rejection of the issue."""
    import math

    import yaml

    from extraction.simulator import scribble_demo, simulate

    big = {"size": [0.6, 0.6], "origin": [0.3, -0.6, 0.65], "yaw": 0.0}
    cases = {
        "no_structure": (scribble_demo(0), None, []),
        "too_few_strokes": (simulate("sweeper", seed=17, repetitions=1), None, []),
        "no_contact": (simulate("duster", seed=18), "low", []),
        "strokes_off_axis": (
            simulate(
                "sweeper",
                seed=14,
                surface=__import__("extraction").Surface(
                    size=tuple(big["size"]), origin=tuple(big["origin"])
                ),
                stroke_angle=math.radians(35),
                repetitions=3,
            ),
            None,
            ["--set", "use_pca=false"],
        ),
        "no_valid_pattern": (
            simulate("sponge", seed=19),
            None,
            ["--set", "zero_displacement_tolerance=1.0"],
        ),
    }
    out = {}
    for name, (sd, surface_kind, extra) in cases.items():
        demo = tmp_path / f"{name}.csv"
        save_demonstration_csv(sd.demonstration, demo)
        s = sd.surface.to_dict()
        if surface_kind == "low":
            s["origin"] = [s["origin"][0], s["origin"][1], s["origin"][2] - 0.04]
        surf = tmp_path / f"{name}.yaml"
        surf.write_text(yaml.safe_dump(s))
        out[name] = (demo, surf, extra)
    return out


def test_every_rejection_is_exit_3_one_line_and_writes_nothing(tmp_path, capsys):
    for name, (demo, surf, extra) in _rejected_cases(tmp_path).items():
        out_file = tmp_path / f"{name}.pattern.json"
        fig = tmp_path / f"{name}.png"
        code, out, err = run(
            capsys,
            "extract",
            str(demo),
            "--surface",
            str(surf),
            "-o",
            str(out_file),
            "--figure",
            str(fig),
            *extra,
        )
        assert code == 3, (name, err)
        assert out == "", name
        assert len(err.strip().splitlines()) == 1, (name, err)
        assert not out_file.exists() and not fig.exists(), name


def _planning_in_a_process(tmp_path):
    """A ``cleanplan plan -v`` process with a JSON, a CSV and a figure output in an empty
    folder, returned (with that folder) once its IK's line is out: the timing under way,
    the outputs staged and nothing made yet."""
    import subprocess
    import sys

    pattern = tmp_path / "p.json"
    assert main(["extract", sample("sponge"), "--surface", TRAINING, "-o", str(pattern)]) == 0
    out = tmp_path / "out"
    out.mkdir()
    table = str(files("planner.examples") / "table.yaml")
    argv = [sys.executable, "-c", "import sys; from planner.cli import main; sys.exit(main())"]
    argv += ["plan", str(pattern), "--surface", table, "-o", str(out / "plan.json")]
    argv += ["--csv", str(out / "plan.csv"), "--figure", str(out / "plan.png"), "-v"]
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    first = proc.stderr.readline()  # -v: the IK's line, the timing under way
    assert first.startswith("ik: "), first
    assert list(out.iterdir()) == []  # outputs staged, nothing made yet
    return proc, out


def test_sigterm_unwinds_and_leaves_no_staged_file(tmp_path):
    """SIGTERM (a scheduler's stop, `timeout`) mid-plan: one line, exit 143, and none of
    the outputs' staged stand-ins left behind (their names are drawn before any work, the
    files made only when written: a SIGKILL while planning leaves none either)."""
    import signal

    proc, out = _planning_in_a_process(tmp_path)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + signal.SIGTERM, err
    assert err.strip().splitlines()[-1] == "cleanplan plan: terminated", err
    assert "ik: " not in err and "Traceback" not in err, err
    assert list(out.iterdir()) == []


def test_a_sigkill_while_planning_leaves_no_staged_file(tmp_path):
    """The staged outputs' hidden files were made before any work (to prove the folder
    writable), so a kill -9 while planning left 0-byte .NAME.*.part.* files that no run
    removed (found by a review: 5 of 10 random kills of plan)."""
    import signal

    proc, out = _planning_in_a_process(tmp_path)
    proc.send_signal(signal.SIGKILL)
    proc.communicate(timeout=60)
    assert proc.returncode == -signal.SIGKILL
    assert list(out.iterdir()) == []


def test_a_ctrl_c_during_the_first_imports_is_one_line(monkeypatch, capsys):
    """The console script (planner.console) and main catch a Ctrl-C while they import
    (about a second: numpy, scipy, Pinocchio); before, it printed a traceback."""
    import builtins
    import sys

    import planner.cli as cli
    import planner.console as console

    real_import = builtins.__import__

    def interrupted(name, *args, **kwargs):
        if name in ("cli", "planner.cli"):  # planner.console: from .cli import main
            raise KeyboardInterrupt
        return real_import(name, *args, **kwargs)

    monkeypatch.delitem(sys.modules, "planner.cli")
    monkeypatch.setattr(builtins, "__import__", interrupted)
    assert console.run() == 130
    monkeypatch.setattr(builtins, "__import__", real_import)
    monkeypatch.setitem(sys.modules, "planner.cli", cli)
    assert capsys.readouterr().err == "cleanplan: interrupted\n"

    def parser():
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "build_parser", parser)
    assert cli.main(["extract", "x.csv", "-o", "p.json"]) == 130
    assert capsys.readouterr().err == "cleanplan extract: interrupted\n"  # as later on


def test_a_sigterm_during_the_first_imports_is_one_line():
    """A SIGTERM before main installed its handler (the imports: about a second) ended the
    process with no line at all (found by a review: export at 195 ms)."""
    import signal
    import subprocess
    import sys
    import time

    code = "import sys; from planner.console import run; sys.exit(run())"
    proc = subprocess.Popen(
        [sys.executable, "-c", code, "plan", "p.json", "--surface", "s.yaml", "-o", "x.json"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 30.0
    while time.monotonic() < deadline:  # until the console has caught SIGTERM (SigCgt)
        status = Path(f"/proc/{proc.pid}/status").read_text()
        caught = int(next(x for x in status.splitlines() if x.startswith("SigCgt:")).split()[1], 16)
        if caught >> (signal.SIGTERM - 1) & 1:
            break
        time.sleep(0.002)
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + signal.SIGTERM, err
    assert err.strip().splitlines() == ["cleanplan plan: terminated"] and out == ""


def test_a_bare_cleanplan_names_every_command(capsys):
    from planner.cli.parser import COMMAND_NAMES, build_parser

    assert main([]) == 2
    err = capsys.readouterr().err
    for name in ("export", "view", *COMMAND_NAMES):
        assert name in err
    listed = build_parser()._subparsers._group_actions[0].choices
    assert tuple(listed) == COMMAND_NAMES


@pytest.mark.parametrize("how", ["swallowed", "turned into an error"])
def test_a_sigterm_a_library_swallowed_is_still_terminated(tmp_path, capsys, monkeypatch, how):
    """A SIGTERM raised in a weakref callback is only printed ("Exception ignored in"), and
    one raised in a library's cleanup may come out as its own error: a demo stopped so ran
    to its end and exited 0, another exited 1 ("Invalid bounding box": found by a review).
    main records the signal, reports it, and keeps no output."""
    import os
    import signal

    import planner.cli.parser as parser

    def command(args):
        with open(args.output, "w") as fh:  # the staged output
            fh.write("x\n")
        try:
            os.kill(os.getpid(), signal.SIGTERM)
        except BaseException:  # noqa: BLE001 - what the library did
            if how != "swallowed":
                raise ValueError("Invalid bounding box") from None
        return 0

    monkeypatch.setattr(parser, "cmd_synthesize", command)
    out = tmp_path / "o.csv"
    code = main(["synthesize", "p.json", "--surface", "s.yaml", "-o", str(out)])
    assert code == 128 + signal.SIGTERM
    assert capsys.readouterr().err.strip().splitlines() == ["cleanplan synthesize: terminated"]
    assert not out.exists() and list(tmp_path.iterdir()) == []
    assert signal.getsignal(signal.SIGTERM) is not signal.SIG_IGN  # restored
