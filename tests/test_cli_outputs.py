"""Output paths that must never be replaced: a device, FIFO or socket, or a symbolic link
(to one, or to a regular file). Each is refused before any work with exit 2 and one line
naming the option, and is left exactly as it was.

No test writes to a real ``/dev`` node: a FIFO and a socket made in ``tmp_path`` stand in
for ``/dev/full``, ``/dev/null`` and ``/dev/stdout`` (a symbolic link).
"""

from __future__ import annotations

import os
import socket
import stat
from pathlib import Path

import pytest

from conftest import _sponge_plan_json, sample_pattern
from extraction import save_pattern
from planner.cli.errors import UsageError
from planner.cli.files import StagedOutputs
from test_cli_badinput import SAMPLES, SMALL, one_line_usage, run


def _snapshot(folder: Path) -> dict[str, tuple[int, str | None, bytes | None]]:
    """Every entry of ``folder``: its type, a link's target, a regular file's bytes."""
    shot = {}
    for entry in sorted(folder.iterdir()):
        mode = os.lstat(entry).st_mode
        target = os.readlink(entry) if stat.S_ISLNK(mode) else None
        data = entry.read_bytes() if stat.S_ISREG(mode) else None
        shot[entry.name] = (stat.S_IFMT(mode), target, data)
    return shot


@pytest.fixture
def files(tmp_path: Path) -> Path:
    save_pattern(sample_pattern("sponge"), tmp_path / "p.json")
    (tmp_path / "s.yaml").write_text(SMALL)
    (tmp_path / "demo.csv").write_bytes(SAMPLES.joinpath("sponge.csv").read_bytes())
    (tmp_path / "plan.json").write_text(_sponge_plan_json())
    os.mkfifo(tmp_path / "fifo")
    os.mkfifo(tmp_path / "fifo.png")
    os.symlink("fifo", tmp_path / "to-fifo")
    os.symlink("fifo.png", tmp_path / "to-fifo.png")
    (tmp_path / "real.json").write_text("keep")
    (tmp_path / "real.png").write_text("keep")
    os.symlink("real.json", tmp_path / "to-real.json")
    os.symlink("real.png", tmp_path / "to-real.png")
    return tmp_path


#: Each command, with its inputs, before the output options.
COMMANDS = {
    "extract": ["extract", "demo.csv"],
    "synthesize": ["synthesize", "p.json", "--surface", "s.yaml"],
    "score": ["score", "demo.csv", "--surface", "s.yaml", "--tool", "sponge"],
    "plan": ["plan", "p.json", "--surface", "s.yaml"],
    "check": ["check", "plan.json"],
    "reach": ["reach", "--surface", "s.yaml"],
}
FIGURE = {"extract", "synthesize", "score", "plan", "reach"}


@pytest.mark.parametrize("command", sorted(COMMANDS))
@pytest.mark.parametrize(
    ("target", "words"),
    [
        ("fifo", ["a FIFO", "not a regular file"]),
        ("to-fifo", ["symbolic link"]),
        ("to-real.json", ["symbolic link"]),
    ],
)
def test_an_output_that_is_not_a_regular_file_is_refused_and_kept(
    files, capsys, monkeypatch, command, target, words
):
    monkeypatch.chdir(files)
    before = _snapshot(files)
    code, out, err = run(capsys, *COMMANDS[command], "-o", target)
    one_line_usage(code, err, "-o/--output", target, *words)
    assert out == ""
    assert _snapshot(files) == before


@pytest.mark.parametrize("command", sorted(FIGURE))
@pytest.mark.parametrize("target", ["fifo.png", "to-fifo.png", "to-real.png"])
def test_a_figure_that_is_not_a_regular_file_is_refused_and_kept(
    files, capsys, monkeypatch, command, target
):
    monkeypatch.chdir(files)
    before = _snapshot(files)
    code, out, err = run(capsys, *COMMANDS[command], "-o", "new.json", "--figure", target)
    one_line_usage(code, err, "--figure", target)
    assert out == ""
    assert _snapshot(files) == before


def test_a_csv_that_is_a_fifo_is_refused(files, capsys, monkeypatch):
    monkeypatch.chdir(files)
    before = _snapshot(files)
    code, _, err = run(capsys, *COMMANDS["plan"], "-o", "new.json", "--csv", "to-fifo")
    one_line_usage(code, err, "--csv", "to-fifo", "symbolic link")
    assert _snapshot(files) == before


def test_a_socket_is_refused(tmp_path, capsys, monkeypatch):
    save_pattern(sample_pattern("sponge"), tmp_path / "p.json")
    (tmp_path / "s.yaml").write_text(SMALL)
    monkeypatch.chdir(tmp_path)
    with socket.socket(socket.AF_UNIX) as sock:
        sock.bind("sock")
        code, _, err = run(capsys, *COMMANDS["synthesize"], "-o", "sock")
        one_line_usage(code, err, "-o/--output", "a socket")
        assert stat.S_ISSOCK(os.lstat("sock").st_mode)


def test_a_regular_file_is_still_replaced(files, capsys, monkeypatch):
    monkeypatch.chdir(files)
    code, _, err = run(capsys, *COMMANDS["synthesize"], "-o", "real.json")
    assert code == 0, err
    assert (files / "real.json").read_text() != "keep"
    assert stat.S_ISREG(os.lstat(files / "real.json").st_mode)
    assert os.readlink(files / "to-real.json") == "real.json"


def test_an_output_that_becomes_a_fifo_while_the_command_runs_is_not_replaced(tmp_path):
    staged = StagedOutputs()
    tmp = staged.stage("output", "-o/--output", str(tmp_path / "out.json"), {})
    tmp.write_text("result")
    os.mkfifo(tmp_path / "out.json")
    with pytest.raises(UsageError, match="FIFO"):
        staged.commit()
    staged.discard()
    assert stat.S_ISFIFO(os.lstat(tmp_path / "out.json").st_mode)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.json"]
