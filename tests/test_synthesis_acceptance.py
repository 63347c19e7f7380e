"""Issue acceptance for synthesis: seeded simulated demonstrations, extracted, tiled and scored.

N cases (default 30; ``CLEANPLAN_N_SYNTH=200`` for the full acceptance run) of varied tools,
styles, axes, signs, surface sizes (0.3-0.9 m) and poses. For each:
* coverage of the path synthesized on the training surface >= 0.97 x the demonstration's;
* coverage >= 0.97 on targets from 0.5x to 2x the training size in each direction;
* every contact sample inside the target.
"""

from __future__ import annotations

import os

import numpy as np
import pytest

from extraction import Surface, extract_pattern
from extraction.simulator import random_case
from planner.scoring import score_poses
from planner.tiling import synthesize
from planner.tools import get_tool

N = int(os.environ.get("CLEANPLAN_N_SYNTH", "30"))
SCALES = (0.5, 1.0, 2.0)
#: Synthesized coverage must reach this fraction of the demonstration's (issue acceptance).
RELATIVE_COVERAGE = 0.97
#: And this absolute coverage on every scaled target.
TARGET_COVERAGE = 0.97


def _scaled(surface: Surface, sx: float, sy: float) -> Surface:
    return Surface(
        size=(surface.size[0] * sx, surface.size[1] * sy), origin=surface.origin, yaw=surface.yaw
    )


@pytest.fixture(scope="module")
def results():
    rows = []
    for seed in range(N):
        case = random_case(seed)
        tool = get_tool(case.truth["tool"])
        pattern = extract_pattern(case.demonstration, case.surface).pattern
        demo = score_poses(
            case.demonstration.position,
            case.demonstration.orientation,
            case.surface,
            tool,
            kind="demonstration",
        )
        worst, inside = np.inf, True
        training = None
        for sx in SCALES:
            for sy in SCALES:
                target = _scaled(case.surface, sx, sy)
                path = synthesize(pattern, target, tool_width=tool.width, tool_depth=tool.depth)
                local = target.to_surface(path.position[path.contact])
                inside &= bool(
                    np.all(target.contains(local, tol=1e-9)) and np.all(np.abs(local[:, 2]) < 1e-9)
                )
                cov = score_poses(
                    path.position, path.orientation, target, tool, contact=path.contact
                )
                worst = min(worst, cov.coverage.fraction)
                if sx == sy == 1.0:
                    training = cov.coverage.fraction
        rows.append((seed, case.truth["tool"], demo.coverage.fraction, training, worst, inside))
    return rows


def test_synthesized_coverage_matches_the_demonstration(results):
    bad = [r for r in results if r[3] < RELATIVE_COVERAGE * r[2]]
    assert not bad, bad


def test_coverage_on_scaled_targets(results):
    bad = [r for r in results if r[4] < TARGET_COVERAGE]
    assert not bad, bad


def test_every_contact_sample_inside_the_target(results):
    assert all(r[5] for r in results)
