"""``cleanplan batch`` through the command line: exit codes, stdout and stderr."""

from __future__ import annotations

from pathlib import Path

import pytest

from planner import cli
from test_batch_fakes import make_project

#: A surface far out of the PR2's reach (3 m in front of the base).
FAR = "size: [0.12, 0.1]\norigin: [3.0, -0.05, 0.7]\nyaw: 0.0\n"


def test_exit_codes_and_streams(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    root = make_project(tmp_path / "p", ["small"])
    (root / "tables" / "far.yaml").write_text(FAR)
    jobs = root / "jobs.yml"
    jobs.write_text(
        "jobs:\n  - {id: x, pattern: sponge.pattern.json, surfaces: [tables/nope.yaml]}\n"
    )
    assert cli.main(["batch", str(jobs), "-o", str(tmp_path / "out")]) == 2
    out, err = capsys.readouterr()
    assert out == ""
    assert "jobs.yml: job 'x', field 'surfaces': file not found: tables/nope.yaml" in err
    assert not (tmp_path / "out").exists()  # nothing ran

    jobs.write_text(
        "jobs:\n  - {id: ok, pattern: sponge.pattern.json, surfaces: [tables/small.yaml]}\n"
        "  - {id: far, pattern: sponge.pattern.json, surfaces: [tables/far.yaml]}\n"
    )
    assert cli.main(["batch", str(jobs), "-o", str(tmp_path / "out"), "--workers", "1"]) == 5
    out, err = capsys.readouterr()
    assert "2 jobs: 1 ok, 0 skipped (unchanged), 1 failed" in out
    assert "] far infeasible" in err and "] far" not in out.split("\n")[0]

    jobs.write_text(
        "jobs:\n  - {id: ok, pattern: sponge.pattern.json, surfaces: [tables/small.yaml]}\n"
    )
    assert cli.main(["batch", str(jobs), "-o", str(tmp_path / "out"), "--retry-failed"]) == 0
    assert "1 jobs: 0 ok, 1 skipped" in capsys.readouterr()[0]
    assert cli.main(["batch", str(jobs), "-o", str(tmp_path / "out"), "--workers", "0"]) == 2
