"""``cleanplan demo`` on the bundled default (the README's quick start) makes and passes
every plan: a change of the robot's limits must not leave the demo's surfaces out of
reach (the PR2's soft limits did: its large surface, then 0.35 x 0.50 m from x = 0.34 m,
needed the elbow past its soft limit; its far and near edges bound the duster and the
scrubber)."""

from __future__ import annotations

import pytest

from planner.demo import run_demo


@pytest.mark.parametrize("tool", ["sponge", "duster", "scrubber"])
def test_the_pr2_demo_plans_and_passes_every_surface(tmp_path, tool):
    summary, failures = run_demo(tmp_path / "demo", tool=tool)
    assert failures == 0, summary
    for name in ("training", "small", "large"):
        assert (tmp_path / "demo" / f"{name}.plan.json").exists()
        assert (tmp_path / "demo" / f"{name}.check.json").exists()
