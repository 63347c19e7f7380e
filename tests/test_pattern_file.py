"""A pattern or surface file's optional keys of the wrong type are named, not a bare
``bad value``, and strings are not numbers."""

from __future__ import annotations

import json

import pytest

from conftest import sample_pattern
from extraction import CleaningPattern, Surface
from extraction.errors import InvalidInput


@pytest.mark.parametrize(
    "key,value",
    [
        ("parameters", None),
        ("parameters", [1, 2]),
        ("diagnostics", "x"),
        ("start", None),
        ("start", [0.1]),
        ("start", ["0.1", 0.2]),
        ("start", [True, 0.2]),
        ("start", [float("nan"), 0.2]),
        ("repetition_axis", "z"),  # was named as application_axis (found by a review)
        ("application_axis", "z"),
    ],
)
def test_a_pattern_key_of_the_wrong_type_is_named(key, value):
    data = json.loads(json.dumps(sample_pattern("sponge").to_dict()))
    data[key] = value
    with pytest.raises(InvalidInput, match=f"field '{key}'"):
        CleaningPattern.from_dict(data, source="p.json")


def test_a_pattern_round_trips_with_its_start():
    pattern = sample_pattern("sponge")
    again = CleaningPattern.from_dict(json.loads(json.dumps(pattern.to_dict())))
    assert again.start == pytest.approx(pattern.start, abs=1e-9) and all(
        isinstance(v, float) for v in again.start
    )


@pytest.mark.parametrize(
    "key,value",
    [("size", ["0.3", 0.3]), ("origin", [0.4, "0", 0.7]), ("normal", [0, 0, "1"]), ("yaw", "0.3")],
)
def test_a_surface_number_written_as_a_string_is_refused(key, value):
    data = {"size": [0.3, 0.3], "origin": [0.4, 0.0, 0.7]}
    data[key] = value
    with pytest.raises(InvalidInput, match=f"field '{key}'"):
        Surface.from_dict(data, source="s.yaml")


def test_an_estimated_training_surface_is_written_to_9_decimals(tmp_path):
    """docs/formats.md: floats are rounded to 9 decimals (an estimated surface's were
    written at full precision, e.g. origin 0.42869539836112025)."""
    from extraction import save_pattern
    from extraction.extract import extract_pattern
    from extraction.simulator import simulate

    pattern = extract_pattern(simulate("sponge", seed=3).demonstration).pattern
    save_pattern(pattern, tmp_path / "p.json")
    surface = json.loads((tmp_path / "p.json").read_text())["training_surface"]
    values = [v for key in ("size", "origin", "normal") for v in surface.get(key, [])]
    values.append(surface["yaw"])
    assert len(values) >= 6
    assert all(v == round(v, 9) for v in values)
    assert any(v != round(v, 6) for v in values)  # an estimate, not a round file value
