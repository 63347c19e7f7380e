"""``cleanplan view --html OUT``: the target is checked before any work (no progress line),
an existing folder is replaced only when it is empty or a page written before, and nothing
else is ever deleted (not the plan it shows, not a neighbour)."""

from __future__ import annotations

import json
import os
import stat
from pathlib import Path

import pytest

from conftest import _sponge_plan_json
from planner.cli import main
from planner.errors import InvalidConfig
from planner.view.html import PAGE_FILES, is_page_folder, write_page


@pytest.fixture(scope="module")
def plan_text() -> str:
    return _sponge_plan_json()


@pytest.fixture
def folder(tmp_path: Path, plan_text: str, monkeypatch) -> Path:
    (tmp_path / "plan.json").write_text(plan_text)
    monkeypatch.chdir(tmp_path)
    return tmp_path


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def _snapshot(folder: Path) -> dict[str, tuple[int, str | None, bytes | None]]:
    """Every entry under ``folder``: its type, a link's target, a regular file's bytes."""
    shot = {}
    for p in sorted(folder.rglob("*")):
        mode = os.lstat(p).st_mode
        shot[str(p.relative_to(folder))] = (
            stat.S_IFMT(mode),
            os.readlink(p) if stat.S_ISLNK(mode) else None,
            p.read_bytes() if stat.S_ISREG(mode) else None,
        )
    return shot


def _refused(code: int, out: str, err: str, *words: str) -> None:
    """Exit 2 with one line naming --html: no progress line, so no work was done."""
    assert code == 2, err
    assert out == ""
    assert len(err.strip().splitlines()) == 1 and err.startswith("cleanplan view: --html "), err
    for w in ("--html", *words):
        assert w in err, err


def test_a_folder_holding_the_input_plan_is_refused_and_kept(folder, capsys):
    (folder / "w").mkdir()
    (folder / "w" / "plan.json").write_text((folder / "plan.json").read_text())
    (folder / "w" / "notes.txt").write_text("x\n")
    before = _snapshot(folder)
    _refused(*run(capsys, "view", "w/plan.json", "--html", "w"), "w", "input")
    assert _snapshot(folder) == before


@pytest.mark.parametrize(
    "contents",
    [
        {"notes.txt": "x"},
        {"index.html": "mine", "scene.js": "mine", "scene.viser": "mine"},  # look-alike
        {"index.html": '<script src="scene.js"></script>', "scene.js": "x", "scene.viser": ""},
        {**{n: "" for n in PAGE_FILES}, "extra": "x"},
    ],
)
def test_a_folder_that_is_not_a_page_is_refused_and_kept(folder, capsys, contents):
    (folder / "w").mkdir()
    for name, text in contents.items():
        (folder / "w" / name).write_text(text)
    before = _snapshot(folder)
    _refused(*run(capsys, "view", "plan.json", "--html", "w"), "w", "not a page")
    assert _snapshot(folder) == before


def test_a_folder_with_a_subfolder_is_refused(folder, capsys):
    (folder / "w" / "sub").mkdir(parents=True)
    before = _snapshot(folder)
    _refused(*run(capsys, "view", "plan.json", "--html", "w"), "not a page")
    assert _snapshot(folder) == before


@pytest.mark.parametrize(
    ("target", "words"),
    [
        ("plan.json", ["plan.json", "not a folder"]),
        ("fifo", ["fifo", "not a folder"]),
        ("to-page", ["to-page", "symbolic link"]),
        ("nodir/x/page", ["nodir/x/page", "'nodir/x' does not exist"]),
        ("plan.json/page", ["plan.json/page", "does not exist"]),
        (".", ["."]),
    ],
)
def test_a_bad_target_is_refused_before_any_work(folder, capsys, target, words):
    os.mkfifo(folder / "fifo")
    (folder / "page").mkdir()
    os.symlink("page", folder / "to-page")
    before = _snapshot(folder)
    _refused(*run(capsys, "view", "plan.json", "--html", target), *words)
    assert _snapshot(folder) == before
    assert not (folder / "nodir").exists()


def test_a_page_written_before_is_replaced_and_nothing_else_is_touched(folder, capsys):
    (folder / ".page.old").mkdir()  # a neighbour with the name the old code deleted
    (folder / ".page.old" / "keep.txt").write_text("keep")
    (folder / "page").mkdir()  # an empty folder: nothing to lose
    code, _, err = run(capsys, "view", "plan.json", "--html", "page")
    assert code == 0, err
    assert sorted(p.name for p in (folder / "page").iterdir()) == sorted(PAGE_FILES)
    assert is_page_folder(folder / "page")
    first = _snapshot(folder)
    code, out, err = run(capsys, "view", "plan.json", "--html", "page")
    assert code == 0, err
    assert json.loads(out)["html"] == "page/index.html"
    assert _snapshot(folder) == first  # same inputs, same bytes; no staging left behind
    assert (folder / ".page.old" / "keep.txt").read_text() == "keep"


def test_write_page_refuses_a_folder_changed_into_a_non_page(tmp_path):
    out = tmp_path / "page"
    write_page(b"rec", out, "t")
    assert is_page_folder(out)
    (out / "mine.txt").write_text("keep")
    with pytest.raises(InvalidConfig, match="not a page"):
        write_page(b"rec", out, "t")
    assert (out / "mine.txt").read_text() == "keep"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["page"]


def test_write_page_does_not_create_parent_folders(tmp_path):
    with pytest.raises(InvalidConfig, match="does not exist"):
        write_page(b"rec", tmp_path / "a" / "b", "t")
    assert list(tmp_path.iterdir()) == []
