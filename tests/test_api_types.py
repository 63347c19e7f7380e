"""The library's entry points name an argument of the wrong type with the project's own
errors, where a file name for a loaded object raised an AttributeError deep inside."""

from __future__ import annotations

from importlib import resources

import pytest

from conftest import SMALL_SURFACE, sample_pattern
from extraction import extract_pattern, load_demonstration
from extraction.errors import InvalidInput
from planner.errors import InvalidConfig
from planner.pipeline import plan_pattern

SAMPLES = resources.files("extraction.samples")


@pytest.mark.parametrize(
    "args,field",
    [
        (("sponge.csv",), "demo"),
        ((None, "training.yaml"), "surface"),
        ((None, None, {"contact_height": 0.01}), "params"),
    ],
)
def test_extract_pattern_names_an_argument_of_the_wrong_type(args, field):
    demo = load_demonstration(SAMPLES / "sponge.csv")
    args = tuple(demo if (i == 0 and a is None) else a for i, a in enumerate(args))
    with pytest.raises(InvalidInput, match=f"field '{field}'.*expected a"):
        extract_pattern(*args)


@pytest.mark.parametrize(
    "args,field",
    [
        (("sponge.pattern.json", SMALL_SURFACE), "pattern"),
        ((None, "table.yaml"), "surface"),
        ((None, SMALL_SURFACE, {"tool": "sponge"}), "options"),
    ],
)
def test_plan_pattern_names_an_argument_of_the_wrong_type(args, field):
    args = tuple(sample_pattern("sponge") if a is None else a for a in args)
    with pytest.raises(InvalidConfig, match=f"field '{field}'.*expected a"):
        plan_pattern(*args)
