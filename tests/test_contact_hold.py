"""The planner refuses a timed trajectory whose contact point leaves the surface
(``planner.pipeline.hold_contact``, ``ContactNotHeld``), at the edge of its tolerance."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from conftest import SMALL_SURFACE, sample_pattern, small_sponge_plan
from planner.errors import ContactNotHeld, ContactOutside, ContactTilted, Infeasible
from planner.ik import IKParams
from planner.pipeline import (
    INSIDE_GATE,
    TILT_GATE,
    PlanOptions,
    contact_poses,
    hold_contact,
    keep_inside,
    keep_upright,
    plan_pattern,
)


@pytest.fixture(scope="module")
def plan():
    return small_sponge_plan()


def _worst(plan) -> tuple[int, float]:
    """The worst contact sample and its distance from the plane, replayed by FK here."""
    traj = plan.trajectory
    idx = np.flatnonzero(traj.contact)
    pos, _ = plan.robot.fk_many(traj.positions[idx], plan.tool.offset)
    off = np.abs((pos - np.asarray(plan.surface.origin)) @ np.asarray(plan.surface.rotation)[:, 2])
    k = int(np.argmax(off))
    return int(idx[k]), float(off[k])


def test_a_real_plan_holds_contact_within_the_ik_tolerance(plan):
    _, worst = _worst(plan)
    assert 0.0 < worst <= IKParams().contact_tolerance
    hold_contact(plan.trajectory, plan.robot, plan.tool, plan.surface, IKParams().contact_tolerance)


def test_the_tolerance_edge_and_the_named_sample(plan):
    sample, worst = _worst(plan)
    hold_contact(plan.trajectory, plan.robot, plan.tool, plan.surface, worst)  # at the edge
    with pytest.raises(ContactNotHeld) as exc:
        hold_contact(plan.trajectory, plan.robot, plan.tool, plan.surface, worst * (1 - 1e-9))
    err = exc.value
    assert err.sample == sample
    assert err.time == pytest.approx(float(plan.trajectory.time[sample]))
    assert err.distance == pytest.approx(worst, rel=1e-9)
    assert f"contact sample {sample} " in str(err) and "ik.contact_tolerance" in str(err)
    assert isinstance(err, Infeasible) and err.exit_code == 4


def test_a_plan_without_contact_samples_is_not_judged(plan):
    traj = plan.trajectory
    lifted = type(traj)(**{**traj.__dict__, "contact": np.zeros_like(traj.contact)})
    hold_contact(lifted, plan.robot, plan.tool, plan.surface, 0.0)


def test_contact_inside_the_surface_at_the_tolerance_edge(plan):
    """A real plan's contact samples stay inside its surface; on a surface cut 2 mm short
    of the farthest contact sample, keep_inside passes at exactly that overshoot and
    names the sample just under it."""
    poses = contact_poses(plan.trajectory, plan.robot, plan.tool)
    keep_inside(plan.trajectory, plan.surface, INSIDE_GATE, poses)
    x = plan.surface.to_surface(poses[1])[:, 0]
    k = int(np.argmax(x))
    short = replace(plan.surface, size=(float(x[k]) - 0.002, plan.surface.size[1]))
    far = float(x[k]) - short.size[0]
    keep_inside(plan.trajectory, short, far + 1e-12, poses)  # at the edge
    with pytest.raises(ContactOutside) as exc:
        keep_inside(plan.trajectory, short, far * (1 - 1e-6), poses)
    assert isinstance(exc.value, Infeasible)
    assert exc.value.sample == int(poses[0][k])
    assert exc.value.distance == pytest.approx(far)


def test_contact_tilt_at_the_tolerance_edge(plan):
    """A real plan's contact frames stay within the check's contact_tilt of the normal;
    keep_upright passes at exactly the worst tilt and names that sample just under it,
    in degrees."""
    poses = contact_poses(plan.trajectory, plan.robot, plan.tool)
    keep_upright(plan.trajectory, plan.surface, TILT_GATE, poses)
    normal = np.asarray(plan.surface.rotation)[:, 2]
    tilt = np.arccos(np.clip(poses[2][:, :, 2] @ normal, -1.0, 1.0))
    k = int(np.argmax(tilt))
    assert 0.0 < tilt[k] <= IKParams().tilt_tolerance
    keep_upright(plan.trajectory, plan.surface, float(tilt[k]), poses)  # at the edge
    with pytest.raises(ContactTilted) as exc:
        keep_upright(plan.trajectory, plan.surface, float(tilt[k]) * (1 - 1e-9), poses)
    err = exc.value
    assert isinstance(err, Infeasible) and err.exit_code == 4
    assert err.sample == int(poses[0][k]) and err.distance == pytest.approx(tilt[k])
    assert err.amount.endswith(" deg") and "contact_tilt" in str(err)


def test_a_tilted_contact_gets_the_contact_rounds_then_is_refused(monkeypatch):
    """With the tilt gate far inside what the IK holds (1e-6 rad), the planner densifies
    the contact waypoints around the tilted sample (CONTACT_ROUNDS) and then exits 4 with
    ContactTilted rather than hand over a plan the check would refuse at that tolerance."""
    import planner.pipeline as pipeline

    monkeypatch.setattr(pipeline, "TILT_GATE", 1e-6)
    said: list[str] = []
    with pytest.raises(ContactTilted) as exc:
        plan_pattern(
            sample_pattern("sponge"),
            SMALL_SURFACE,
            PlanOptions(tool="sponge"),
            progress=said.append,
        )
    assert exc.value.tolerance == 1e-6
    rounds = [m for m in said if m.startswith("contact: sample ")]
    assert len(rounds) == pipeline.CONTACT_ROUNDS and all(m.count(" deg;") == 1 for m in rounds)
