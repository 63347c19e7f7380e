"""Tests of planner.tools: the shipped tools file and the validation of bad ones."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from planner.errors import InvalidConfig
from planner.tools import Tool, get_tool, load_tools

GOOD = {
    "class": "omnidirectional",
    "width": 0.09,
    "depth": 0.06,
    "offset": [0.0, 0.0, 0.12, 1.0, 0.0, 0.0, 0.0],
    "max_speed": 0.25,
}


def _write(tmp_path, entry=None, data=None):
    file = tmp_path / "tools.yaml"
    file.write_text(yaml.safe_dump(data if data is not None else {"tools": {"pad": entry}}))
    return file


def test_shipped_tools_are_the_papers_six():
    tools = load_tools()
    assert list(tools) == ["sweeper", "squeegee", "lint_roller", "duster", "sponge", "scrubber"]
    for name in ("sweeper", "squeegee", "lint_roller"):
        assert tools[name].tool_class == "unidirectional"
    for name in ("duster", "sponge", "scrubber"):
        assert tools[name].tool_class == "omnidirectional"
    for tool in tools.values():
        assert tool.width > 0 and tool.depth > 0 and tool.max_speed > 0
        assert tool.offset.shape == (7,)
        assert np.linalg.norm(tool.offset[3:]) == pytest.approx(1.0, abs=1e-12)
        assert not tool.offset.flags.writeable
    sponge = tools["sponge"]
    assert (sponge.width, sponge.depth, sponge.max_speed) == (0.09, 0.06, 0.25)


def test_get_tool_and_unknown_name_lists_known():
    assert get_tool("squeegee").width == 0.25
    with pytest.raises(InvalidConfig) as err:
        get_tool("mop")
    assert "sponge" in str(err.value) and "sweeper" in str(err.value)
    assert err.value.field == "tools.mop"


def test_equality_compares_offset():
    a = get_tool("sponge")
    b = Tool("sponge", "omnidirectional", 0.09, 0.06, a.offset.copy(), 0.25)
    c = Tool("sponge", "omnidirectional", 0.09, 0.06, a.offset + 0.01, 0.25)
    assert a == b and hash(a) == hash(b)
    assert a != c


def test_custom_file_is_read(tmp_path):
    tools = load_tools(_write(tmp_path, GOOD))
    assert list(tools) == ["pad"] and tools["pad"].depth == 0.06


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"class": "bidirectional"}, "tools.pad.class"),
        ({"width": -0.1}, "tools.pad.width"),
        ({"width": 90}, "tools.pad.width"),  # millimetres
        ({"depth": "wide"}, "tools.pad.depth"),
        ({"depth": True}, "tools.pad.depth"),
        ({"max_speed": float("nan")}, "tools.pad.max_speed"),
        ({"max_speed": 1e-9}, "tools.pad.max_speed"),  # under MIN_TOOL_SPEED
        ({"offset": [0.1, 0.0, 0.0]}, "tools.pad.offset"),
        ({"offset": [0.1, 0, 0, 0, 0, 0, 2.0]}, "tools.pad.offset"),  # not a unit quaternion
        ({"offset": [0.1, 0, 0, 0, 0, 0, "w"]}, "tools.pad.offset"),
        ({"colour": "blue"}, "tools.pad.colour"),
    ],
)
def test_bad_entry_names_the_field(tmp_path, change, field):
    file = _write(tmp_path, {**GOOD, **change})
    with pytest.raises(InvalidConfig) as err:
        load_tools(file)
    assert err.value.field == field
    assert err.value.source == str(file)


def test_missing_key_is_named(tmp_path):
    entry = {k: v for k, v in GOOD.items() if k != "depth"}
    with pytest.raises(InvalidConfig) as err:
        load_tools(_write(tmp_path, entry))
    assert err.value.field == "tools.pad.depth" and "missing" in str(err.value)


def test_bad_files(tmp_path):
    with pytest.raises(InvalidConfig, match="not found"):
        load_tools(tmp_path / "absent.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("tools: [unclosed\n")
    with pytest.raises(InvalidConfig, match="malformed YAML"):
        load_tools(bad)
    with pytest.raises(InvalidConfig) as err:
        load_tools(_write(tmp_path, data={"tool": {}}))
    assert err.value.field == "tools"
    with pytest.raises(InvalidConfig):
        load_tools(_write(tmp_path, data={"tools": {}}))
    with pytest.raises(InvalidConfig) as err:
        load_tools(_write(tmp_path, data={"tools": {"pad": [1, 2]}}))
    assert err.value.field == "tools.pad"
