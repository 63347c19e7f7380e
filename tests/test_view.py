"""``cleanplan view`` without a browser: the plan scene's arrays, the page folder, bad input."""

from __future__ import annotations

import json
import socket
from pathlib import Path

import numpy as np
import pytest

from conftest import _sponge_plan_json
from planner.check import check_plan
from planner.checks.tolerances import CheckTolerances
from planner.cli import main
from planner.view import ViewParams, build_view, load_plan_scene, write_html
from planner.view.playback import stroke_step


@pytest.fixture(scope="module")
def plan_file(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("view") / "small.plan.json"
    path.write_text(_sponge_plan_json())
    return path


@pytest.fixture(scope="module")
def multi_file(tmp_path_factory) -> Path:
    """A two-segment plan: the sponge plan from two base poses 5 cm apart (the second's
    samples replayed from its own base, so its contact path is shifted)."""
    plan = json.loads(_sponge_plan_json())
    segments = []
    for pose in ([0.0, 0.0, 0.0], [0.0, 0.05, 0.0]):
        trajectory = json.loads(json.dumps(plan))
        trajectory["robot"]["base_pose"] = pose
        segments.append({"base_pose": pose, "trajectory": trajectory})
    path = tmp_path_factory.mktemp("view") / "two.plan.json"
    path.write_text(json.dumps({"format": "cleanplan.multi_plan/1", "segments": segments}))
    return path


def test_heat_map_covers_what_the_check_covers(plan_file):
    resolution = CheckTolerances().coverage_resolution
    scene = load_plan_scene(plan_file, ViewParams(heat_resolution=resolution))
    covered = float(np.count_nonzero(scene.heat)) / scene.heat.size
    assert covered == pytest.approx(check_plan(plan_file)["coverage"].value, abs=1e-12)
    assert scene.heat.max() >= 2  # neighbouring strokes overlap


def test_strokes_speed_and_clock(plan_file):
    scene = load_plan_scene(plan_file)
    data = json.loads(plan_file.read_text())
    assert len(scene.strokes) == data["report"]["path"]["strokes"]
    seg = scene.segments[0]
    assert scene.duration == pytest.approx(data["points"][-1]["time_from_start"])
    # contact-point speed from FK, against the executed path's own finite differences
    steps = np.linalg.norm(np.diff(seg.executed, axis=0), axis=1) / np.diff(seg.time)
    assert np.max(np.abs(0.5 * (seg.speed[:-1] + seg.speed[1:]) - steps)) < 0.05
    first = scene.strokes[0]
    assert stroke_step(scene, 0.0, +1) == first.start
    assert stroke_step(scene, first.start, -1) == 0.0
    assert stroke_step(scene, scene.strokes[-1].start, +1) == scene.duration
    k, i = scene.segment_at(first.start)
    assert seg.plan.contact[i] and k == 0


def test_multi_base_plan_plays_segments_in_order(multi_file):
    scene = load_plan_scene(multi_file)
    one, two = scene.segments
    assert two.offset == pytest.approx(one.time[-1])
    assert scene.duration == pytest.approx(2 * one.time[-1])
    assert len(scene.strokes) == 2 * sum(1 for s in scene.strokes if s.segment == 0)
    assert scene.segment_at(two.offset + 1.0)[0] == 1
    shift = two.executed[one.plan.contact] - one.executed[one.plan.contact]
    assert np.allclose(shift, [0.0, 0.05, 0.0], atol=1e-9)


def test_the_clock_numbers_strokes_and_bases_from_0_as_the_files_and_figures(multi_file):
    """The multi-base figure, stderr and ``segments[k]`` say base 0 and base 1; the path
    file's stroke ids start at 0 (the viewer said "base 1 of 2", "stroke 1 of 4")."""
    from planner.view.playback import Player

    scene = load_plan_scene(multi_file)
    player = type("P", (), {"scene": scene})()
    n = sum(1 for s in scene.strokes if s.segment == 0)
    second = scene.strokes[n]  # the second base's first stroke
    k, i = scene.segment_at(second.start)
    caption = Player.caption(player, second.start, k, i)
    assert caption.endswith(f", stroke {n} (strokes 0-{2 * n - 1}), base 1 (bases 0-1)")
    first = Player.caption(player, scene.strokes[0].start, 0, 0)
    assert ", stroke 0 (" in first and ", base 0 (bases 0-1)" in first
    assert Player.caption(player, 0.0, 0, 0).endswith(", lift, base 0 (bases 0-1)")


def test_page_folder_is_deterministic(plan_file, tmp_path):
    pages = []
    for name in ("a", "b"):
        session = build_view(plan_file, params=ViewParams(recording_rate=2.0))
        try:
            pages.append(write_html(session, tmp_path / name, "small"))
        finally:
            session.stop()
    a, b = (p.parent for p in pages)
    assert sorted(p.name for p in a.iterdir()) == ["index.html", "scene.js", "scene.viser"]
    for name in ("index.html", "scene.js", "scene.viser"):
        assert (a / name).read_bytes() == (b / name).read_bytes(), name
    html = (a / "index.html").read_text()
    assert '<script src="scene.js"></script>' in html and "small - cleanplan" in html


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_cli_html_writes_the_page(plan_file, tmp_path, capsys):
    code, out, err = run(capsys, "view", str(plan_file), "--html", str(tmp_path / "page"))
    assert code == 0, err
    assert json.loads(out) == {"html": str(tmp_path / "page" / "index.html"), "kind": "plan"}
    assert "view: recording" in err


def test_cli_rejects_what_is_not_a_plan(tmp_path, capsys):
    bad = tmp_path / "x.json"
    bad.write_text('{"format": "something/1"}')
    code, out, err = run(capsys, "view", str(bad))
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and "field 'format'" in err


def test_cli_names_a_missing_mesh(plan_file, tmp_path, capsys):
    urdf = tmp_path / "arm.urdf"
    data = json.loads(plan_file.read_text())
    from planner.checks.replay import resolve_urdf

    original = resolve_urdf(data["robot"]["urdf"], plan_file.parent)
    meshes = original.parents[1] / "meshes"
    text = original.read_text().replace(
        "package://example-robot-data/robots/pr2_description/meshes/", f"{meshes}/"
    )
    urdf.write_text(text.replace("forearm.stl", "no_such_forearm.stl"))
    data["robot"]["urdf"] = str(urdf)
    plan = tmp_path / "p.plan.json"
    plan.write_text(json.dumps(data))
    code, _, err = run(capsys, "view", str(plan), "--html", str(tmp_path / "page"))
    assert code == 2
    assert len(err.strip().splitlines()) == 3  # two progress lines, then the error
    assert "no_such_forearm.stl' does not exist" in err
    assert not (tmp_path / "page").exists()


def test_cli_refuses_a_port_in_use(plan_file, capsys):
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        code, out, err = run(capsys, "view", str(plan_file), "--port", str(port))
    assert code == 2 and out == ""
    # checked before any work: the error is the only line (no "view: replaying ...")
    (line,) = err.strip().splitlines()
    assert f"port {port} on 127.0.0.1 is in use" in line


def test_pattern_and_demonstration_page(tmp_path, capsys):
    from importlib import resources

    from conftest import sample_pattern
    from extraction import save_pattern
    from planner.view.demo_scene import pattern_on_surface

    pattern = sample_pattern("sponge")
    placed = pattern_on_surface(pattern)
    assert np.allclose(placed[0, :2], pattern.start)
    assert np.all(placed[:, 0] >= -1e-9) and np.all(
        placed[:, 0] <= pattern.training_surface.size[0]
    )
    path = tmp_path / "sponge.pattern.json"
    save_pattern(pattern, path)
    demo = str(resources.files("extraction.samples") / "sponge.csv")
    code, out, err = run(capsys, "view", str(path))
    assert code == 2 and "--demo" in err
    code, out, err = run(capsys, "view", str(path), "--demo", demo, "--html", str(tmp_path / "p"))
    assert code == 0, err
    assert json.loads(out)["kind"] == "demo"
    assert (tmp_path / "p" / "scene.viser").stat().st_size > 1000
    # --topic and --set read the demonstration: bags only, loader checks only, with --demo
    page = ["--html", str(tmp_path / "q")]
    code, _, err = run(capsys, "view", str(path), "--demo", demo, "--topic", "/p", *page)
    assert code == 2 and "--topic applies to bags only" in err
    code, _, err = run(capsys, "view", str(path), "--set", "load.bag_stamp=log", *page)
    assert code == 2 and "they go with --demo" in err
    code, _, err = run(capsys, "view", str(path), "--demo", demo, "--set", "use_force=0", *page)
    assert code == 2 and "view's --set takes the loader's checks" in err
    code, _, err = run(
        capsys, "view", str(path), "--demo", demo, "--set", "load.min_samples=100000", *page
    )
    assert code == 2 and "needs at least 100000" in err and not (tmp_path / "q").exists()


def test_the_demonstration_is_segmented_with_its_patterns_thresholds():
    """The viewer segments the demonstration again with the pattern's own thresholds (its
    ``parameters``), not the defaults."""
    from extraction.extract import ExtractionParams, extract_pattern
    from extraction.simulator import simulate
    from planner.view.demo_scene import pattern_params

    params = ExtractionParams(lift_min_height=0.009, contact_height=0.011)
    pattern = extract_pattern(simulate("sweeper", seed=2).demonstration, None, params).pattern
    assert "alternating" in pattern.parameters  # not a threshold: left out
    import dataclasses

    got, want = dataclasses.asdict(pattern_params(pattern)), dataclasses.asdict(params)
    assert got == pytest.approx(want, abs=1e-9)  # the file keeps 9 decimals
    assert got["lift_min_height"] == 0.009 and got["contact_height"] == 0.011


def test_live_controls_play_to_the_end_and_step_by_stroke(plan_file):
    import time

    session = build_view(plan_file, port=0)
    try:
        controls = session.add_controls()
        scene = session.player.scene
        controls.slider.value = scene.duration - 1.0
        controls.speed.value = "x4"
        controls.play.value = True
        deadline = time.monotonic() + 30.0
        while controls.play.value and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not controls.play.value  # stopped by itself at the end
        assert controls.slider.value == pytest.approx(scene.duration, abs=0.01)
        assert session.player.time == pytest.approx(controls.slider.value, abs=1e-9)
        assert "| shoulder_pan |" in controls.table.content
    finally:
        session.stop()
    assert controls.stop.is_set()


def test_robot_yaml_names_the_urdf(plan_file, tmp_path, capsys):
    from importlib import resources

    robot = resources.files("planner.robots") / "pr2.yaml"
    data = json.loads(plan_file.read_text())
    data["robot"]["urdf"] = "/nowhere/pr2.urdf"
    moved = tmp_path / "moved.plan.json"
    moved.write_text(json.dumps(data))
    code, _, err = run(capsys, "view", str(moved), "--html", str(tmp_path / "a"))
    assert code == 2 and "/nowhere/pr2.urdf" in err
    code, _, err = run(
        capsys, "view", str(moved), "--robot", str(robot), "--html", str(tmp_path / "b")
    )
    assert code == 0, err


@pytest.mark.parametrize("robot", ["panda", "ur5"])
def test_a_reach_map_of_an_arm_without_a_torso_is_viewable(robot, tmp_path, capsys):
    """reach writes such a robot's torso as 0.0; the page refused it as a torso to set."""
    (tmp_path / "t.yaml").write_text("size: [0.2, 0.2]\norigin: [0.35, -0.1, 0.0]\n")
    code, _, err = run(
        capsys, "reach", "--robot", robot, "--surface", str(tmp_path / "t.yaml"),
        "--tool", "sponge", "--resolution", "0.05", "-o", str(tmp_path / "r.json"),
    )  # fmt: skip
    assert code == 0, err
    code, out, err = run(capsys, "view", str(tmp_path / "r.json"), "--html", str(tmp_path / "p"))
    assert code == 0, err
    assert json.loads(out)["kind"] == "reach" and (tmp_path / "p" / "index.html").is_file()


@pytest.mark.parametrize(
    ("host", "words"),
    [("10.255.255.1", "cannot serve on 10.255.255.1"), ("999.1.1.1", "is not a host name")],
)
def test_cli_refuses_a_host_it_cannot_serve_on(plan_file, capsys, host, words):
    """Before: viser's server thread failed and the command waited forever, silent."""
    code, out, err = run(capsys, "view", str(plan_file), "--host", host, "--port", "0")
    assert code == 2 and out == ""
    (line,) = err.strip().splitlines()
    assert "field '--host'" in line and words in line


def test_cli_refuses_a_plan_with_nan(plan_file, tmp_path, capsys):
    """Before: served, the panel showing +nan and the arm not drawn."""
    plan = json.loads(plan_file.read_text())
    for point in plan["points"]:
        point["positions"] = [float("nan")] * len(point["positions"])
    bad = tmp_path / "nan.plan.json"
    bad.write_text(json.dumps(plan))  # NaN: Python's JSON extension, read as NaN
    code, _, err = run(capsys, "view", str(bad), "--html", str(tmp_path / "page"))
    assert code == 2 and "field 'points[0].positions[0]'" in err
    assert "is not a finite number" in err and not (tmp_path / "page").exists()


def test_ctrl_c_stops_the_viewer_with_130(plan_file):
    """Ctrl-C while serving: exit 130 and one 'interrupted' line, as every command (before:
    exit 0, silent), and nothing on stdout."""
    import signal
    import subprocess
    import sys
    import time

    proc = subprocess.Popen(
        [sys.executable, "-m", "planner.cli", "view", str(plan_file), "--port", "0"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    lines = []
    deadline = time.monotonic() + 120.0
    while time.monotonic() < deadline:
        line = proc.stderr.readline()
        lines.append(line)
        if "Ctrl-C to stop" in line or not line:
            break
    assert "Ctrl-C to stop" in lines[-1], lines
    time.sleep(0.5)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert err.strip().splitlines()[-1] == "cleanplan view: interrupted"
    assert out == ""


def test_the_joint_table_gives_the_position_in_its_range_as_the_figure(plan_file):
    """0 and 1 at the limits, as the plan figure's 'position / range' (it was |2n - 1|: 0 at
    mid-range, 1 at either limit)."""
    from planner.view.playback import Player

    scene = load_plan_scene(plan_file)
    seg = scene.segments[0]
    table = Player.joint_table(type("P", (), {"scene": scene})(), 0, 0)
    rows = table.splitlines()[2:]
    assert table.splitlines()[0] == "| joint | q [rad] | q / range | vel | acc |"
    for j, row in enumerate(rows):
        cell = row.split("|")[3].strip()
        if seg.joints.continuous[j]:
            assert cell == "cont."
        else:
            lo, hi = seg.joints.lower[j], seg.joints.upper[j]
            assert float(cell) == pytest.approx(
                (seg.plan.positions[0, j] - lo) / (hi - lo), abs=0.006
            )
