"""TOPP-RA stroke timing: limits proven at 1 kHz, the speed cap, cusps, failures."""

from __future__ import annotations

import numpy as np
import pytest

from planner.errors import InvalidConfig, TimingInfeasible
from planner.timing import Limits, StrokeInput, TimingParams, time_stroke

NAMES = tuple(f"j{i}" for i in range(7))
VEL = np.array([2.0, 2.0, 2.0, 2.0, 3.0, 3.0, 3.0])
ACC = np.array([1.5, 1.5, 2.0, 2.0, 3.0, 3.0, 3.0])
JERK = 10.0 * ACC
RAMP = float(np.max(ACC / JERK))
"""The box-filter window of every piece [s] with jerk-limited strokes: the jerk-limited
cost of a rest-to-rest piece."""
JERK_LIMITED = TimingParams(stroke_jerk=True)
"""Strokes held to the jerk limits too (by default only velocity and acceleration)."""
MODES = pytest.mark.parametrize("params", [TimingParams(), JERK_LIMITED], ids=["va", "jerk"])


def window(params: TimingParams) -> float:
    return RAMP if params.stroke_jerk else params.ramp_window


def near_optimal(rep, slack=1.05, params=JERK_LIMITED) -> bool:
    """executed <= slack * TOPP-RA optimum + two windows per piece (ramps and re-timing)."""
    return rep["executed"] <= slack * rep["optimum"] + 2 * window(params) * rep["pieces"]


A = np.array([[0.5, 0.2, 0.0], [0.0, 0.4, 0.1], [0.0, 0.0, 0.0]])
"""Contact position = A @ q[:3] in the test paths: the contact speed is |A qd[:3]|."""


def limits(vel=VEL, acc=ACC, jerk=JERK) -> Limits:
    return Limits(NAMES, vel, acc, jerk)


def smooth_path(n: int) -> np.ndarray:
    u = np.linspace(0.0, 1.0, n)
    return np.column_stack(
        [
            0.4 * np.sin(2 * u),
            0.5 * u,
            0.1 * np.sin(3 * u),
            -1.0 + 0.2 * u,
            0.05 * u,
            0.1 * np.cos(2 * u),
            0.3 * u,
        ]
    )


def zigzag_path(n: int, legs: int) -> np.ndarray:
    """Joint 0 follows a triangle wave: a cusp (reversal) every 1/legs of the path."""
    u = np.linspace(0.0, 1.0, n)
    tri = np.abs(((u * legs) % 2.0) - 1.0)
    q = smooth_path(n)
    q[:, 0] = 0.3 * tri
    q[:, 1] = 0.05 * u
    return q


def stroke_of(q: np.ndarray) -> StrokeInput:
    return StrokeInput.from_positions(q, q[:, :3] @ A.T, np.ones(len(q), dtype=bool))


def sample_pieces(timing, period=1e-3):
    """Independent 1 kHz resampling of every piece: list of (t, q, qd, qdd)."""
    out = []
    for p in timing.pieces:
        t = np.arange(int(round(p.duration / period)) + 1) * period
        q, qd, qdd, _ = p.evaluate(t)
        out.append((t, q, qd, qdd))
    return out


def assert_within_limits(
    timing, lim: Limits, v_max: float | None = None, cap_tol=1.01, params=JERK_LIMITED
):
    for t, _, qd, qdd in sample_pieces(timing):
        assert np.all(np.abs(qd) <= lim.velocity)
        assert np.all(np.abs(qdd) <= lim.acceleration)
        jerk = np.abs(np.diff(qdd, axis=0)) / np.diff(t)[:, None]  # mean over each 1 ms
        if params.stroke_jerk:
            assert np.all(jerk <= 1.001 * lim.jerk)
        else:
            # continuous acceleration: no jump, the reported worst jerk is the measured one
            assert np.all(np.abs(np.diff(qdd, axis=0)) <= 0.5 * lim.acceleration)
            assert jerk.max() <= 1.01 * timing.report["jerk_ratio"] * lim.jerk.max()
        # at rest with zero acceleration at both ends
        np.testing.assert_allclose(qdd[[0, -1]], 0.0, atol=1e-9)
        np.testing.assert_allclose(qd[[0, -1]], 0.0, atol=1e-9)
        if v_max is not None:
            speed = np.linalg.norm(qd[:, :3] @ A.T, axis=1)
            assert speed.max() <= cap_tol * v_max


@MODES
def test_smooth_stroke_within_limits_at_1khz_and_near_optimal(params):
    lim = limits()
    st = stroke_of(smooth_path(500))
    timing = time_stroke(st, lim, 0.25, params, segment=1)
    assert timing.report["pieces"] == 1
    assert_within_limits(timing, lim, 0.25, params=params)
    rep = timing.report
    assert rep["optimum"] + window(params) <= rep["executed"]
    assert near_optimal(rep, params=params)
    assert rep["executed"] >= rep["lower_bound"]
    # ends exactly on the dt grid, and is still moving half a period before its end
    steps = timing.pieces[0].duration / 0.01
    assert abs(steps - round(steps)) < 1e-9
    assert (
        np.abs(timing.pieces[0].evaluate(np.array([timing.pieces[0].duration - 0.005]))[1]).max()
        > 0.0
    )


def test_pieces_start_and_end_at_rest_on_their_waypoints():
    q = zigzag_path(400, 4)
    timing = time_stroke(stroke_of(q), limits(), 0.25, TimingParams(), segment=3)
    corners = timing.report["corners"]
    bounds = [0, *corners, len(q) - 1]
    assert len(timing.pieces) == len(bounds) - 1
    for piece, a, b in zip(timing.pieces, bounds[:-1], bounds[1:], strict=True):
        p, v, _, _ = piece.evaluate(np.array([0.0, piece.duration]))
        np.testing.assert_allclose(p[0], q[a], atol=1e-9)
        np.testing.assert_allclose(p[1], q[b], atol=1e-6)
        np.testing.assert_allclose(v, 0.0, atol=1e-6)
        assert piece.segment == 3 and piece.kind == "stroke"


def test_speed_cap_binds_when_joints_are_fast():
    lim = limits(vel=10 * VEL, acc=20 * ACC)
    st = stroke_of(smooth_path(300))
    v_max = 0.05
    timing = time_stroke(st, lim, v_max, TimingParams(), segment=1)
    speeds = np.concatenate(
        [np.linalg.norm(qd[:, :3] @ A.T, axis=1) for _, _, qd, _ in sample_pieces(timing)]
    )
    assert speeds.max() <= 1.01 * v_max
    assert speeds.max() >= 0.98 * v_max  # the cap, not the joints, is binding
    rep = timing.report
    assert rep["lower_bound"] <= rep["optimum"] <= 1.1 * rep["lower_bound"]


@MODES
def test_zigzag_cusps_are_cut_and_limits_hold(params):
    q = zigzag_path(600, 6)
    lim = limits()
    timing = time_stroke(stroke_of(q), lim, 0.25, params, segment=1)
    # every reversal of joint 0 is a corner (cusp at waypoints near k * 100)
    corners = np.array(timing.report["corners"])
    for k in range(1, 6):
        assert np.min(np.abs(corners - 100 * k)) <= 1
    assert_within_limits(timing, lim, 0.25, params=params)
    rep = timing.report
    assert near_optimal(rep, params=params)
    assert rep["velocity_ratio"] <= 1.001 and rep["acceleration_ratio"] <= 1.001
    assert (rep["jerk_ratio"] <= 1.001) is params.stroke_jerk


def test_regression_uncut_cusp_overshoots_the_path():
    """Why we cut: a spline through a cusp leaves the waypoints' range."""
    q = zigzag_path(60, 2)
    uncut = time_stroke(stroke_of(q), limits(), 0.25, TimingParams(corner_angle=np.pi), 1)
    cut = time_stroke(stroke_of(q), limits(), 0.25, TimingParams(), 1)
    lo, hi = q[:, 0].min(), q[:, 0].max()

    def excursion(timing):
        q0 = np.concatenate([s[1][:, 0] for s in sample_pieces(timing)])
        return max(lo - q0.min(), q0.max() - hi)

    over_uncut, over_cut = excursion(uncut), excursion(cut)
    assert len(uncut.pieces) == 1 and len(cut.pieces) >= 2
    assert over_cut <= 1e-6 and over_uncut > 1e-4


def test_between_grid_overshoot_is_retimed_not_returned():
    """The filtered profile and the spline between grid points exceed a limit somewhere."""
    q = zigzag_path(600, 6)
    with pytest.raises(TimingInfeasible, match="re-timings") as err:
        time_stroke(stroke_of(q), limits(), 0.25, TimingParams(max_retimes=0), segment=5)
    assert err.value.segment == 5
    timing = time_stroke(stroke_of(q), limits(), 0.25, TimingParams(), segment=5)
    assert timing.report["retimes"] >= 1


def test_zero_velocity_limit_is_timing_infeasible_with_toppra_status():
    vel = VEL.copy()
    vel[2] = 0.0
    with pytest.raises(TimingInfeasible, match="toppra") as err:
        time_stroke(stroke_of(smooth_path(50)), limits(vel=vel), 0.25, TimingParams(), segment=7)
    assert err.value.segment == 7


def test_zero_speed_cap_is_timing_infeasible():
    with pytest.raises(TimingInfeasible, match="toppra"):
        time_stroke(stroke_of(smooth_path(50)), limits(), 0.0, TimingParams(), segment=1)


def test_input_validation_names_the_field():
    q = smooth_path(10)
    with pytest.raises(InvalidConfig, match="arc_length"):
        StrokeInput(q, np.linspace(1.0, 0.0, 10), np.ones(10, dtype=bool))
    with pytest.raises(InvalidConfig, match="limits.jerk"):
        Limits(NAMES, VEL, ACC, JERK[:6])
    with pytest.raises(InvalidConfig, match="stroke.angles"):
        time_stroke(
            StrokeInput(q[:, :6], np.zeros(10), np.ones(10, bool)), limits(), 0.2, TimingParams(), 1
        )


def test_duplicate_waypoints_are_merged():
    q = smooth_path(100)
    q = np.repeat(q, 2, axis=0)
    timing = time_stroke(stroke_of(q), limits(), 0.25, TimingParams(), 1)
    assert len(timing.pieces) == 1
    assert_within_limits(timing, limits(), 0.25, params=TimingParams())


def test_5000_waypoints_are_timed_on_their_full_grid():
    """A 5000-waypoint stroke is timed on every waypoint (its speed is a benchmark row,
    not a unit test: scripts/bench.py, dense plan)."""
    st = stroke_of(smooth_path(5000))
    timing = time_stroke(st, limits(), 0.25, TimingParams(), 1)
    assert timing.report["grid_points"] >= 2 * 5000 - 1
    assert near_optimal(timing.report, params=TimingParams())


@MODES
@pytest.mark.parametrize("seed", range(4))
def test_random_paths_are_proven_within_limits(seed, params):
    """Seeded random smooth joint paths with random limits: the 1 kHz proof holds."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(30, 300))
    u = np.linspace(0.0, 1.0, n)
    freq = rng.uniform(0.5, 3.0, size=7)
    amp = rng.uniform(0.05, 0.6, size=7)
    q = amp * np.sin(np.outer(u, freq) * 2 * np.pi + rng.uniform(0, np.pi, size=7))
    lim = limits(vel=rng.uniform(0.3, 3.0, 7), acc=rng.uniform(0.5, 3.0, 7))
    v_max = float(rng.uniform(0.05, 0.5))
    timing = time_stroke(stroke_of(q), lim, v_max, params, 1)
    assert_within_limits(timing, lim, v_max, params=params)
    rep = timing.report
    # jerk-limited, random paths may need a uniform slow-down for the curvature jerk
    assert near_optimal(rep, slack=1.08 if params.stroke_jerk else 1.05, params=params)


def test_cusp_split_across_two_waypoints_is_cut():
    """Regression: a cusp whose tip falls between waypoints turns 90 + 90 degrees, each
    under a 100 degree threshold; it must still be cut, a smooth bend not."""
    from planner.timing.corners import corner_indices

    q = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [2.0, 0.05], [1.0, 0.05], [0.0, 0.05]])
    cuts = corner_indices(q, np.radians(100.0))
    assert cuts.tolist() == [2, 3]  # both ends of the chord across the tip
    t = np.linspace(0.0, np.pi, 40)
    arc = np.column_stack([np.cos(t), np.sin(t)])
    assert corner_indices(arc, np.radians(45.0)).size == 0
