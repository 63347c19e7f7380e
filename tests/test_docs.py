"""The docs match the code: generated parameter page, packaging list, README commands."""

from __future__ import annotations

import re
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.skipif(not (ROOT / "scripts").is_dir(), reason="needs the source checkout")


def test_parameters_page_is_current():
    proc = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "gen_parameters_doc.py"), "--check"],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stderr


def test_every_parameter_has_a_reason():
    text = (ROOT / "docs" / "parameters.md").read_text()
    rows = [r for r in text.splitlines() if r.startswith("| `")]
    assert len(rows) > 50
    empty = [r for r in rows if r.rstrip().endswith("|  |") or r.rstrip().endswith("| |")]
    assert not empty, empty


def test_the_parameters_page_writes_a_default_exactly_where_its_digits_allow():
    """A row's default parses to the field's value, or (an irrational angle) to it within
    6 significant digits: 1 + 1e-9 is not written as 1."""
    import math
    import re

    from planner.checks.tolerances import CheckTolerances

    text = (ROOT / "docs" / "parameters.md").read_text()
    sections = {
        part.split("`", 1)[0]: dict(re.findall(r"^\| `(\w+)` \| `([^`]*)` \|", part, flags=re.M))
        for part in text.split("\n## `")[1:]
    }
    check = sections["planner.checks.tolerances.CheckTolerances"]
    assert check["sample_limit_factor"] == repr(CheckTolerances().sample_limit_factor)
    assert check["declared_limit_factor"] == repr(CheckTolerances().declared_limit_factor)
    ik = sections["planner.ik.params.IKParams"]
    assert math.isclose(float(ik["tilt_tolerance"]), math.radians(1.0), rel_tol=1e-6)
    multi = sections["planner.reach.multi.MultiParams"]
    assert multi["reach"] == "ReachParams()" and multi["bases"] == "BaseParams()"


def test_every_package_is_listed_in_pyproject():
    """A package missing from [tool.setuptools] packages would be absent from the wheel."""
    listed = set(
        tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"]
    )
    found = {
        ".".join(p.parent.relative_to(ROOT / "src").parts)
        for p in (ROOT / "src").rglob("__init__.py")
    }
    assert found - listed == set()


def test_readme_quick_start_is_two_commands_and_ci_runs_the_test_one():
    readme = (ROOT / "README.md").read_text()
    block = re.search(r"## Quick start\s+```(?:bash|sh)?\n(.*?)```", readme, flags=re.S)
    assert block, "README has a Quick start code block"
    commands = [
        c for c in block.group(1).strip().splitlines() if c.strip() and not c.startswith("#")
    ]
    assert len(commands) == 2
    assert "cleanplan demo" in commands[0]
    assert commands[1].strip() in (ROOT / ".ci" / "run").read_text()


def test_the_check_tolerances_ranges_on_the_page_are_the_codes():
    """Each check tolerance's row gives the range the code enforces (the page gave
    jerk_factor [0, 10], the range of a finite-difference tolerance's own jerk_factor key,
    while the check refuses below 1)."""
    import dataclasses
    import math

    from planner.checks.tolerances import RANGES, CheckTolerances

    text = (ROOT / "docs" / "parameters.md").read_text()
    section = text.split("CheckTolerances", 1)[1]
    names = {f.name for f in dataclasses.fields(CheckTolerances)}
    assert set(RANGES) <= names
    for name, (low, high, closed) in RANGES.items():
        row = next(r for r in section.splitlines() if r.startswith(f"| `{name}` |"))
        shown = row.split("|")[3].strip()
        assert shown == f"{'[' if closed else '('}{low:g}, {high:g}]", (name, shown)
        assert math.isfinite(high)
