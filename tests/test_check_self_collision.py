"""Tests of the ``self_clearance`` check (planner.checks.self_collision): a real plan passes
and agrees with an exhaustive oracle, a folded arm with the gripper in the torso fails
naming sample and pair, the tolerance edge, the excluded pairs are the documented ones at
their documented distances, and the broad phase never hides a closer pair.

The oracle places every collision mesh with Pinocchio's own ``updateGeometryPlacements``
and measures every (arm, body) pair with coal, independently of planner.checks.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import math
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import pytest

from conftest import SMALL_SURFACE
from planner.check import CheckTolerances, check_plan
from planner.checks.meshes import (
    arm_meshes,
    box_bounds,
    hull_bounds,
    link_meshes,
    mesh_poses,
    package_dirs,
    signed_distance,
)
from planner.checks.plan_file import parse_plan
from planner.checks.replay import Replay, resolve_urdf
from planner.checks.self_collision import (
    BODY_LINKS,
    EXCLUDED_PAIRS,
    body_meshes,
    check_self_clearance,
    checked_pairs,
    relative_poses,
)
from planner.errors import InvalidConfig

SURFACE = SMALL_SURFACE  # the surface of the shared real_plan fixture (conftest.py)
#: The planner's rest pose [rad] (the plans start and end there).
REST = [-0.7, -0.4, -1.2, -1.0, 0.0, -1.5, 0.0]
#: Shoulder panned inward, elbow folded: the gripper in the torso (found by a grid search
#: over pan, lift and upper-arm roll with the elbow at its limit; the oracle confirms it).
FOLDED = [0.7, 0.0, -1.6, -2.3, 0.0, -1.0, 0.0]
URDF = "example-robot-data:pr2_description/urdf/pr2.urdf"
TOL = CheckTolerances()


def clearance(plan: dict, tol: CheckTolerances = TOL):
    (data,) = parse_plan(plan, None, Path.cwd())
    return check_self_clearance(data, Replay(data), tol.self_penetration)


@functools.cache
def _oracle_model():
    urdf = resolve_urdf(URDF, Path.cwd())
    model = pin.buildModelFromUrdf(str(urdf))
    geom = pin.buildGeomFromUrdf(
        model, str(urdf), pin.GeometryType.COLLISION, package_dirs=package_dirs(urdf)
    )
    hulls = [
        coal.Convex.convexHull(list(np.asarray(g.geometry.vertices())), False, "Qt")
        if isinstance(g.geometry, coal.BVHModelBase)
        else g.geometry
        for g in geom.geometryObjects
    ]
    return model, geom, hulls


def oracle(angles, torso: float = 0.15, exclude: bool = True) -> dict[tuple[str, str], float]:
    """Signed distance [m] of every (r_ link, body link) pair at one arm configuration."""
    model, geom, hulls = _oracle_model()
    data, gdata = model.createData(), geom.createData()
    q = pin.neutral(model)
    q[model.joints[model.getJointId("torso_lift_joint")].idx_q] = torso
    names = [f"r_{n}_joint" for n in ("shoulder_pan", "shoulder_lift", "upper_arm_roll")]
    names += [f"r_{n}_joint" for n in ("elbow_flex", "forearm_roll", "wrist_flex", "wrist_roll")]
    for name, a in zip(names, angles, strict=True):
        j = model.joints[model.getJointId(name)]
        if j.nq == 2:
            q[j.idx_q : j.idx_q + 2] = math.cos(a), math.sin(a)
        else:
            q[j.idx_q] = a
    pin.framesForwardKinematics(model, data, q)
    pin.updateGeometryPlacements(model, data, geom, gdata)
    links = [model.frames[g.parentFrame].name for g in geom.geometryObjects]
    skip = {("r_" + a, b) for a, b in EXCLUDED_PAIRS} if exclude else set()
    out = {}
    for i, a in enumerate(links):
        for k, b in enumerate(links):
            if a.startswith("r_") and b in BODY_LINKS and (a, b) not in skip:
                pa, pb = gdata.oMg[i], gdata.oMg[k]
                out[(a, b)] = coal.distance(
                    hulls[i],
                    coal.Transform3s(pa.rotation, pa.translation),
                    hulls[k],
                    coal.Transform3s(pb.rotation, pb.translation),
                    coal.DistanceRequest(),
                    coal.DistanceResult(),
                )
    return out


def pair_of(detail: str) -> tuple[str, str]:
    """(arm link, body link) named in a detail 'sample i (t=...), A x mm into|clear of B'."""
    words = detail.split(";")[0].split(", ", 1)[1].split()
    return words[0], words[-1]


def test_real_plan_passes_and_matches_the_oracle(real_plan):
    item = clearance(real_plan)
    assert item.passed, item
    assert item.name == "self_clearance" and item.relation == ">=" and item.unit == "m"
    assert item.limit == pytest.approx(-TOL.self_penetration)
    assert 0.0 < item.value < 0.3 and f"sample {item.sample}" in item.detail
    assert "clear of" in item.detail
    arm, body = pair_of(item.detail)
    angles = real_plan["points"][item.sample]["positions"]
    assert oracle(angles)[(arm, body)] == pytest.approx(item.value, abs=1e-9)
    # exhaustive on a subsample (every 25th point and the worst one)
    keep = sorted({*range(0, len(real_plan["points"]), 25), item.sample})
    exact = [min(oracle(real_plan["points"][i]["positions"]).values()) for i in keep]
    sub = copy.deepcopy(real_plan)
    sub["points"] = [real_plan["points"][i] for i in keep]
    assert clearance(sub).value == pytest.approx(min(exact), abs=1e-9)
    report = check_plan(real_plan)
    names = [i.name for i in report.items]
    assert names.index("self_clearance") == names.index("table_clearance") + 1
    assert report["self_clearance"].passed


def test_folded_arm_in_the_torso_fails_naming_sample_and_pair(real_plan):
    truth = oracle(FOLDED)
    (arm, body), depth = min(truth.items(), key=lambda kv: kv[1])
    assert depth < -0.05 and body == "torso_lift_link" and arm.startswith("r_gripper")
    plan = real_plan
    plan["points"] = plan["points"][:30]
    assert clearance(plan).passed
    for i in (9, 21):
        plan["points"][i]["positions"] = list(FOLDED)
    item = clearance(plan)
    assert not item.passed and item.sample in (9, 21)
    assert item.value == pytest.approx(depth, abs=1e-9)
    assert pair_of(item.detail) == (arm, body)
    assert f"into {body}" in item.detail and "2 samples beyond 1.00 mm" in item.detail
    report = check_plan(plan)
    assert "self_clearance" in report.failed


def test_tolerance_edge(real_plan):
    """The folded sample passes exactly when the allowed penetration reaches its depth."""
    plan = copy.deepcopy(real_plan)
    plan["points"] = plan["points"][:20]
    plan["points"][5]["positions"] = list(FOLDED)
    depth = -clearance(plan).value
    for extra, passes in ((1e-7, True), (-1e-7, False)):
        tol = dataclasses.replace(TOL, self_penetration=depth + extra)
        assert clearance(plan, tol).passed is passes
    # a real plan's margin: zero tolerance still passes, a negative one is refused
    assert clearance(real_plan, dataclasses.replace(TOL, self_penetration=0.0)).passed
    for bad in (-1e-3, math.nan):
        with pytest.raises(InvalidConfig) as err:
            clearance(plan, dataclasses.replace(TOL, self_penetration=bad))
        assert err.value.field == "self_penetration"


def test_exclusions_are_the_documented_ones():
    """The excluded pairs overlap at rest by the documented depths and at every torso
    height; upper_arm_roll / torso (excluded by the planner) is clear at rest and checked."""
    rest = oracle(REST, exclude=False)
    documented = {
        ("r_shoulder_pan_link", "torso_lift_link"): -0.1893,
        ("r_shoulder_pan_link", "base_link"): -0.1668,
        ("r_shoulder_lift_link", "torso_lift_link"): -0.0612,
        ("r_upper_arm_roll_link", "torso_lift_link"): 0.1103,
        ("r_upper_arm_link", "torso_lift_link"): 0.0271,
    }
    for pair, value in documented.items():
        assert rest[pair] == pytest.approx(value, abs=1e-4), pair
    excluded = {("r_" + a, b) for a, b in EXCLUDED_PAIRS}
    assert excluded == {p for p, v in documented.items() if v < 0}
    for torso in (0.0, 0.31):  # the lift's range: the overlap is by construction
        assert all(oracle(REST, torso, exclude=False)[p] < -0.03 for p in excluded)
    assert min(oracle(REST).values()) > 0.02  # everything checked is clear at rest
    urdf = resolve_urdf(URDF, Path.cwd())
    arm, body = arm_meshes(urdf, "r_"), body_meshes(link_meshes(urdf))
    assert {m.link for m in body} == set(BODY_LINKS)
    assert not any(m.link.startswith("l_") for m in body)  # the left arm is not the body
    checked = checked_pairs(arm, body, "r_")
    skipped = {(a.link, b.link) for j, a in enumerate(arm) for k, b in enumerate(body)}
    skipped -= {
        (a.link, b.link) for j, a in enumerate(arm) for k, b in enumerate(body) if checked[j, k]
    }
    assert skipped == excluded


def test_broad_phase_bounds_every_pair_and_finds_the_true_minimum(real_plan):
    rng = np.random.default_rng(3)
    (data,) = parse_plan(real_plan, None, Path.cwd())
    replay = Replay(data)
    info = replay.joint_info()
    lo = np.where(info.continuous, -math.pi, info.lower)
    hi = np.where(info.continuous, math.pi, info.upper)
    plan = dataclasses.replace(data, positions=rng.uniform(lo, hi, (40, 7)))
    urdf = resolve_urdf(data.urdf, data.folder)
    arm, body = arm_meshes(urdf, "r_"), body_meshes(link_meshes(urdf))
    checked = checked_pairs(arm, body, "r_")
    rotation, translation = mesh_poses(replay, arm + body, plan.positions, replay.world_from_root())
    exact = np.full((40, len(arm), len(body)), np.inf)
    for b, mesh in enumerate(body):
        r, t = relative_poses(rotation, translation, len(arm), len(arm) + b)
        coarse = box_bounds(arm, r, t - mesh.centre, mesh.extent)
        tight = hull_bounds(arm, r, t - mesh.centre, mesh.extent, np.ones(coarse.shape, bool))
        for s in range(40):
            for j in np.flatnonzero(checked[:, b]):
                exact[s, j, b] = signed_distance(arm[j], r[s, j], t[s, j], mesh.hull)
        assert np.all(coarse <= tight + 1e-12)
        assert np.all(tight[:, checked[:, b]] <= exact[:, checked[:, b], b] + 1e-9)
    for s in (0, 17):  # the relative poses agree with the oracle's placement
        truth = oracle(plan.positions[s])
        got = {
            (arm[j].link, body[b].link): exact[s, j, b]
            for j in range(len(arm))
            for b in range(len(body))
            if checked[j, b]
        }
        assert got.keys() == truth.keys()
        assert all(got[p] == pytest.approx(truth[p], abs=1e-9) for p in truth)
    item = check_self_clearance(plan, replay, TOL.self_penetration)
    assert item.value == pytest.approx(exact.min(), abs=1e-12)
    assert item.sample == int(np.unravel_index(np.argmin(exact), exact.shape)[0])
    offending = int(np.sum(exact.min(axis=(1, 2)) < -TOL.self_penetration))
    assert f"{offending} samples beyond" in item.detail


def test_header_nan_is_not_evaluated_and_non_finite_samples_are_skipped(real_plan):
    plan = copy.deepcopy(real_plan)
    plan["points"][3]["positions"][0] = float("nan")
    item = clearance(plan)
    assert item.passed and "1 non-finite samples not replayed" in item.detail
    plan["surface"]["yaw"] = float("nan")
    report = check_plan(plan)
    assert "not evaluated" in report["self_clearance"].detail
    assert not report["self_clearance"].passed
