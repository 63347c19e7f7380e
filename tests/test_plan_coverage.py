"""A plan's reported coverage is the one `cleanplan check` measures, on part of a surface
too, and a plan tiled over a surface whose samples cannot cover it is refused."""

from __future__ import annotations

import pytest

from conftest import sample_pattern, small_sponge_plan
from extraction import Surface
from planner.check import CheckTolerances, check_plan
from planner.errors import SPARSE_SAMPLES, CoverageShort
from planner.pipeline import (
    COVERAGE_GATE,
    PlanOptions,
    contact_spacing,
    executed_coverage,
    plan_pattern,
)


@pytest.fixture(scope="module")
def sponge_plan():
    return small_sponge_plan()


# SMALL_SURFACE is 0.15 x 0.15 m at (0.45, -0.35, 0.65): the plan covers a quarter of the
# first, and a strip of the second (its stroke ends lie on the shared edges)
LARGER = [
    Surface(size=(0.3, 0.3), origin=(0.45, -0.35, 0.65), yaw=0.0),
    Surface(size=(0.25, 0.15), origin=(0.35, -0.35, 0.65), yaw=0.0),
]


@pytest.mark.parametrize("larger", LARGER)
def test_the_reported_coverage_of_a_partly_covered_surface_is_the_checked_one(sponge_plan, larger):
    # a segment of a multi-base plan covers only its part of the surface: the planner's
    # figure and the check's must still agree within the check's coverage_shortfall
    cov = executed_coverage(sponge_plan.trajectory, sponge_plan.robot, sponge_plan.tool, larger)
    assert 0.2 < cov < 0.8
    plan = sponge_plan.to_plan_dict()
    plan["surface"] = {"size": list(larger.size), "origin": list(larger.origin), "yaw": 0.0}
    plan["report"]["coverage"] = cov
    report = check_plan(plan, CheckTolerances(coverage_min=0.0))
    item = next(it for it in report.items if it.name == "coverage_reported")
    assert item.passed, item.detail
    measured = next(it for it in report.items if it.name == "coverage").value
    assert abs(measured - cov) < 1e-3


def test_the_gate_is_the_checks_coverage_min():
    assert COVERAGE_GATE == CheckTolerances().coverage_min


def test_a_plan_sampled_too_sparsely_to_cover_its_surface_is_refused():
    # at 1 Hz a sweeper's contact samples lie ~0.16 m apart: the 0.2 m footprint swept
    # along the chords misses the surface's edges, and the check would refuse the plan
    table = Surface(size=(0.3, 0.3), origin=(0.4, -0.45, 0.65), yaw=0.0)  # examples/table.yaml
    options = PlanOptions(tool="sweeper", rate=1.0)
    with pytest.raises(
        CoverageShort, match=r"raise the sample rate \(--rate; a batch job.s rate\)"
    ) as err:
        plan_pattern(sample_pattern("sweeper"), table, options)
    assert err.value.coverage < COVERAGE_GATE
    assert err.value.spacing > SPARSE_SAMPLES * err.value.width
    assert err.value.exit_code == 4


def test_the_contact_spacing_is_the_largest_step_within_a_stroke(sponge_plan):
    spacing = contact_spacing(sponge_plan)
    # at 100 Hz and the sponge's cleaning speed (at most 0.1 m/s) a step is under 1 mm
    assert 0.0 < spacing < 1.5e-3
