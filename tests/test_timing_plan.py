"""time_plan + assembly: fixed-period samples, rest at boundaries, FD consistency, contact flags."""

from __future__ import annotations

import numpy as np
import pytest

from planner.errors import InvalidConfig
from planner.timing import Limits, StrokeInput, TimingParams, TransitionInput, time_plan

NAMES = tuple(f"j{i}" for i in range(7))
VEL = np.array([2.0, 2.0, 2.0, 2.0, 3.0, 3.0, 3.0])
ACC = np.array([1.5, 1.5, 2.0, 2.0, 3.0, 3.0, 3.0])
JERK = 10.0 * ACC
REST = np.array([-0.5, 0.3, -1.4, -1.6, 0.0, -1.1, 0.0])
LIFT = np.array([0.0, -0.08, 0.0, 0.1, 0.0, 0.02, 0.0])
DT = 0.01


def stroke(n: int, offset: float, legs: int = 0) -> StrokeInput:
    u = np.linspace(0.0, 1.0, n)
    q = np.column_stack(
        [
            offset + 0.3 * u,
            0.4 * np.sin(u),
            0.1 * np.sin(3 * u),
            -1.0 + 0.2 * u,
            0.05 * u,
            0.1 * np.cos(2 * u),
            0.3 * u,
        ]
    )
    if legs:
        q[:, 1] = 0.3 * np.abs(((u * legs) % 2.0) - 1.0)
    return StrokeInput.from_positions(q, 0.8 * q[:, :3], np.ones(n, dtype=bool))


def _inputs():
    strokes = [stroke(200, 0.0), stroke(300, 0.1, legs=4)]
    a, b = strokes
    transitions = [
        TransitionInput((a.angles[0] + LIFT)[None]),
        TransitionInput(np.vstack([a.angles[-1] + LIFT, b.angles[0] + LIFT])),
        TransitionInput((b.angles[-1] + LIFT)[None]),
    ]
    return strokes, transitions


@pytest.fixture(scope="module", params=[False, True], ids=["va", "jerk"])
def plan(request):
    """The plan with velocity-and-acceleration strokes and jerk-limited ones (default)."""
    strokes, transitions = _inputs()
    limits = Limits(NAMES, VEL, ACC, JERK)
    params = TimingParams(dt=DT, stroke_jerk=request.param)
    return time_plan(strokes, transitions, REST, limits, 0.25, params), strokes, params


def jerk_bound(timed) -> float:
    """Multiple of JERK the plan's jerk stays within: 1 when strokes are jerk-limited,
    else the proof's measured worst stroke ratio (transitions are always within 1)."""
    return max(1.0, timed.report["proof"]["stroke_jerk_ratio"])


def test_samples_at_fixed_period_from_rest_to_rest(plan):
    timed, _, _ = plan
    tr = timed.trajectory
    np.testing.assert_allclose(tr.time, np.arange(len(tr)) * DT, rtol=0, atol=1e-12)
    np.testing.assert_allclose(tr.positions[[0, -1]], [REST, REST], atol=1e-9)
    np.testing.assert_allclose(tr.velocities[[0, -1]], 0.0, atol=1e-9)
    assert tr.joint_names == NAMES
    rep = timed.report
    assert rep["duration"] == pytest.approx(tr.duration)
    assert rep["stroke_time"] + rep["transition_time"] == pytest.approx(tr.duration)


def test_every_segment_boundary_is_a_sample_at_rest(plan):
    tr = plan[0].trajectory
    starts = [k for k, _, _ in tr.meta["segment_starts"]]
    assert len(starts) >= 2 + 1 + 5 + 2 + 3  # approach legs, pieces and lifts
    np.testing.assert_allclose(tr.velocities[starts], 0.0, atol=1e-6)


def test_limits_hold_at_every_sample(plan):
    tr = plan[0].trajectory
    assert np.all(np.abs(tr.velocities) <= 1.001 * VEL)
    assert np.all(np.abs(tr.accelerations) <= 1.001 * ACC)


def test_sampled_velocity_matches_positions_by_finite_differences(plan):
    tr = plan[0].trajectory
    cd = (tr.positions[2:] - tr.positions[:-2]) / (2 * DT)
    # |central difference - v| <= amax * dt / 2 holds for any motion with |qdd| <= amax
    assert np.all(np.abs(cd - tr.velocities[1:-1]) <= 0.5 * ACC * DT * 1.001 + 1e-9)
    # and it is much tighter than that on most samples (a real test of v, not of the bound)
    assert np.median(np.abs(cd - tr.velocities[1:-1])) < 1e-3 * VEL.min()


def test_sampled_acceleration_matches_velocities_by_finite_differences(plan):
    tr = plan[0].trajectory
    kinds = np.empty(len(tr), dtype=object)
    bounds = tr.meta["segment_starts"] + [[len(tr) - 1, None, None]]
    for (k0, kind, _), (k1, _, _) in zip(bounds[:-1], bounds[1:], strict=True):
        kinds[k0 + 1 : k1] = kind  # interior samples of each segment
    cd = (tr.velocities[2:] - tr.velocities[:-2]) / (2 * DT)
    err = np.abs(cd - tr.accelerations[1:-1])
    # jerk-limited Ruckig legs and box-filtered TOPP-RA strokes alike:
    # |central difference - a| <= jmax * dt / 2 at every sample
    assert {"transition", "stroke"} <= set(kinds[1:-1])
    assert np.all(err <= 0.5 * jerk_bound(plan[0]) * JERK * DT * 1.001 + 1e-9)
    # and accelerations are zero where segments meet (continuous across boundaries)
    starts = [k for k, _, _ in tr.meta["segment_starts"]]
    np.testing.assert_allclose(tr.accelerations[starts], 0.0, atol=1e-9)


def test_contact_flags_mark_the_strokes(plan):
    timed, strokes, _ = plan
    tr = timed.trajectory
    assert not tr.contact[0] and not tr.contact[-1]
    stroke_samples = sum(s["executed"] for s in timed.report["strokes"]) / DT
    assert tr.contact.sum() == pytest.approx(stroke_samples, abs=3)
    # while in contact, the positions are near the strokes' waypoints
    pts = np.vstack([s.angles for s in strokes])
    d = np.min(np.linalg.norm(tr.positions[tr.contact][:, None, :] - pts[None], axis=2), axis=1)
    assert d.max() < 0.02


def test_report_durations(plan):
    rep = plan[0].report
    jerk_limited = plan[2].stroke_jerk
    # each rest-to-rest piece costs at least one box-filter window: max(a / J) when
    # jerk-limited, else TimingParams.ramp_window
    ramp = float(np.max(ACC / JERK)) if jerk_limited else TimingParams().ramp_window
    for s in rep["strokes"]:
        assert s["lower_bound"] <= s["optimum"] <= s["optimum"] + ramp <= s["executed"]
        assert s["executed"] <= 1.05 * s["optimum"] + 2 * ramp * s["pieces"]
        assert s["ramp"] == pytest.approx(ramp * s["pieces"])
        # the optimum never counts the jerk: the jerk path-speed cap only lengthens it
        assert s["optimum"] <= s["capped_optimum"] + 1e-9
        if not jerk_limited:
            assert s["capped_optimum"] == s["optimum"]
    assert [t["legs"] for t in rep["transitions"]] == [2, 3, 2]
    assert rep["proof"]["stroke_velocity_ratio"] <= 1.001


def test_report_claims_where_the_jerk_limits_hold(plan):
    """``jerk_limited`` is the claim the 1 kHz proof backs: true exactly when the strokes
    were held to the jerk limits, and then their worst jerk ratio is within tolerance."""
    rep = plan[0].report
    assert rep["jerk_limited"] is plan[2].stroke_jerk
    if rep["jerk_limited"]:
        assert rep["proof"]["stroke_jerk_ratio"] <= 1.0 + rep["proof"]["limit_tolerance"]


def test_strokes_are_jerk_limited_by_default():
    assert TimingParams().stroke_jerk is True


def test_deterministic():
    s = [stroke(80, 0.0)]
    tr = [TransitionInput(np.zeros((0, 7))), TransitionInput(np.zeros((0, 7)))]
    lim = Limits(NAMES, VEL, ACC, JERK)
    a = time_plan(s, tr, REST, lim, 0.25).trajectory
    b = time_plan(s, tr, REST, lim, 0.25).trajectory
    assert np.array_equal(a.positions, b.positions) and np.array_equal(
        a.accelerations, b.accelerations
    )


def test_transition_count_must_match():
    lim = Limits(NAMES, VEL, ACC, JERK)
    with pytest.raises(InvalidConfig, match="transitions"):
        time_plan([stroke(20, 0.0)], [TransitionInput(np.zeros((0, 7)))], REST, lim, 0.25)


def test_plan_json_from_time_plan_is_byte_deterministic(tmp_path, plan):
    from planner.trajectory import load_plan_json, save_plan_json

    timed, _, params = plan
    lim = Limits(NAMES, VEL, ACC, JERK)
    kw = dict(
        robot={"urdf": "u", "base_pose": [0, 0, 0], "fixed_joints": {}},
        tool={"name": "sponge", "frame": "f", "offset": [0] * 7, "width": 0.09},
        surface={"size": [0.4, 0.3], "origin": [0.4, 0, 0.7], "yaw": 0.0},
        limits=lim.to_dict(),
    )
    save_plan_json(
        timed.trajectory,
        tmp_path / "a.json",
        report={"coverage": 1.0, "timings": timed.report},
        **kw,
    )
    again = time_plan(*_inputs(), REST, lim, 0.25, params)
    save_plan_json(
        again.trajectory,
        tmp_path / "b.json",
        report={"coverage": 1.0, "timings": again.report},
        **kw,
    )
    assert (tmp_path / "a.json").read_bytes() == (tmp_path / "b.json").read_bytes()
    back, header = load_plan_json(tmp_path / "a.json")
    assert len(back) == len(timed.trajectory)
    assert (
        header["report"]["timings"]["strokes"][1]["pieces"]
        == timed.report["strokes"][1]["pieces"]
        >= 5
    )


def test_the_proof_is_no_coarser_than_the_check_and_the_samples():
    """The proof's period and tolerance are bounded by the plan check's (1 kHz, jerk
    0.1 % over): a coarser or looser proof would hand over plans the check refuses."""
    from planner.checks.tolerances import CheckTolerances
    from planner.timing.inputs import MAX_CHECK_PERIOD, MAX_LIMIT_TOLERANCE

    check = CheckTolerances()
    assert MAX_CHECK_PERIOD == 1.0 / check.resample_rate
    assert MAX_LIMIT_TOLERANCE == pytest.approx(check.jerk_factor - 1.0, rel=1e-12)
    for name, edge in (("check_period", MAX_CHECK_PERIOD), ("limit_tolerance", 1e-3)):
        assert getattr(TimingParams(**{name: edge}), name) == edge
        with pytest.raises(InvalidConfig, match=f"timing.{name}"):
            TimingParams(**{name: edge * (1 + 1e-9)})
    assert TimingParams(dt=0.01).proof_period == 1e-3
    assert TimingParams(dt=2e-4).proof_period == 2e-4


def test_above_1_khz_the_jerk_between_samples_holds_as_the_check_measures_it():
    """At 5 kHz the output samples are finer than the 1 kHz proof; the proof then runs at
    dt, so the jerk between consecutive samples (the check's jerk_strokes) stays within
    the limit."""
    dt = 2e-4
    strokes, transitions = _inputs()
    params = TimingParams(dt=dt)
    timed = time_plan(strokes, transitions, REST, Limits(NAMES, VEL, ACC, JERK), 0.25, params)
    traj = timed.trajectory
    jerk = np.abs(np.diff(traj.accelerations, axis=0)) / dt
    assert timed.report["proof"]["check_period"] == dt
    assert np.max(jerk / JERK) <= 1.0 + params.limit_tolerance


def test_time_stretching_parameters_are_bounded_and_the_proof_samples_too():
    """A ramp window of 1e9 x a / J or a shrink of 1e-9 asked for 1e9 proof samples (7 GB,
    exit 1): both are refused, and so is any segment past MAX_PROOF_SAMPLES."""
    from planner.errors import TimingInfeasible
    from planner.timing.inputs import TIMING_RANGES
    from planner.timing.segment import MAX_PROOF_SAMPLES, dense_times

    for name in ("retime_shrink", "ramp_factor", "geometric_jerk_share"):
        lo, hi = TIMING_RANGES[name]
        assert getattr(TimingParams(**{name: lo}), name) == lo
        if name != "retime_shrink":  # it is < 1 (its own rule)
            assert getattr(TimingParams(**{name: hi}), name) == hi
        for bad in (lo * (1 - 1e-9), hi * (1 + 1e-9)):
            with pytest.raises(InvalidConfig, match=f"timing.{name}"):
                TimingParams(**{name: bad})
    assert len(dense_times(MAX_PROOF_SAMPLES * 1e-3, 1e-3)) == MAX_PROOF_SAMPLES + 1
    with pytest.raises(TimingInfeasible, match="segment 3 .*MAX_PROOF_SAMPLES"):
        dense_times(MAX_PROOF_SAMPLES * 1e-3 * (1 + 1e-6), 1e-3, segment=3)
