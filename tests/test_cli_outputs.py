"""Output paths that must never be replaced: a device, FIFO or socket, or a symbolic link
(to one, or to a regular file). Each is refused before any work with exit 2 and one line
naming the option, and is left exactly as it was.

No test writes to a real ``/dev`` node: a FIFO and a socket made in ``tmp_path`` stand in
for ``/dev/full``, ``/dev/null`` and ``/dev/stdout`` (a symbolic link).
"""

from __future__ import annotations

import errno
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


def _full_disk(monkeypatch, code: int = errno.ENOSPC) -> None:
    """Every fsync fails as on a full device (the atomic writer's temporary file is made,
    written and removed again)."""

    def fsync(fd: int) -> None:
        raise OSError(code, os.strerror(code))

    monkeypatch.setattr(os, "fsync", fsync)


@pytest.mark.parametrize("code", [errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EACCES])
@pytest.mark.parametrize(
    ("command", "option"),
    [
        ("extract", "-o/--output"),
        ("synthesize", "-o/--output"),
        ("score", "-o/--output"),
        ("extract", "--figure"),
    ],
)
def test_an_output_that_cannot_be_written_is_a_usage_error(
    files, capsys, monkeypatch, command, option, code
):
    """A full disk (or a quota, a read-only file system) while an output is written exits
    2 with one line naming the option and the path, and leaves nothing behind; it was an
    internal error (exit 1)."""
    monkeypatch.chdir(files)
    before = _snapshot(files)
    extra = ["--figure", "new.png"] if option == "--figure" else []
    _full_disk(monkeypatch, code)  # the figure is written first: its write fails
    code_, out, err = run(capsys, *COMMANDS[command], "-o", "new.json", *extra)
    target = "new.png" if option == "--figure" else "new.json"
    one_line_usage(code_, err, f"{option} {target}", os.strerror(code), "cannot write it")
    assert out == ""
    assert _snapshot(files) == before


def test_a_csv_that_cannot_be_written_is_named_and_the_plan_is_not_written(
    tmp_path, capsys, monkeypatch
):
    save_pattern(sample_pattern("sponge"), tmp_path / "p.json")
    (tmp_path / "s.yaml").write_text(SMALL)
    monkeypatch.chdir(tmp_path)
    before = _snapshot(tmp_path)
    import planner.trajectory

    def full(traj, path):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(planner.trajectory, "save_plan_csv", full)
    code, out, err = run(capsys, *COMMANDS["plan"], "-o", "new.json", "--csv", "new.csv")
    one_line_usage(code, err, "--csv new.csv", "No space left on device")
    assert "-o/--output" not in err
    assert _snapshot(tmp_path) == before


def test_a_full_disk_outside_writing_names_every_output(tmp_path):
    """A write that fails for want of room without saying which output it was writing
    names all of them, and removes every temporary file."""
    import argparse

    from planner.cli.files import staged_outputs

    args = argparse.Namespace(
        command="plan", output=str(tmp_path / "a.json"), csv=str(tmp_path / "a.csv")
    )
    with pytest.raises(UsageError) as info, staged_outputs(args):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
    assert "-o/--output" in str(info.value) and "--csv" in str(info.value)
    assert "No space left on device" in str(info.value)
    assert list(tmp_path.iterdir()) == []


def test_a_full_disk_in_a_command_without_staged_outputs_is_a_usage_error(
    tmp_path, capsys, monkeypatch
):
    """view, batch and demo write their own folders: a write that fails for want of room
    is exit 2 naming the output, not an internal error."""
    import planner.cli.parser as parser

    def view(args):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    real = parser.build_parser

    def build():
        p = real()
        p._subparsers._group_actions[0].choices["view"].set_defaults(func=view)
        return p

    monkeypatch.setattr("planner.cli.build_parser", build)
    (tmp_path / "plan.json").write_text("{}")
    code, _, err = run(capsys, "view", str(tmp_path / "plan.json"), "--html", "page")
    one_line_usage(code, err, "--html page", "No space left on device")
