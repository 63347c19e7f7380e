"""The local clock warp of a stroke piece: exact calculus, local slow-down, limits kept."""

from __future__ import annotations

import numpy as np

import planner.timing.strokes as strokes
from planner.timing import Limits, StrokeInput, TimingParams, time_stroke
from planner.timing.warp import LATTICE_SUM, ClockWarp

NAMES = tuple(f"j{i}" for i in range(7))
VEL = np.array([2.0, 2.0, 2.0, 2.0, 3.0, 3.0, 3.0])
ACC = np.array([1.5, 1.5, 2.0, 2.0, 3.0, 3.0, 3.0])
LIMITS = Limits(NAMES, VEL, ACC, 10.0 * ACC)


def raised_warp() -> tuple[ClockWarp, np.ndarray, np.ndarray]:
    tau = np.linspace(0.0, 5.0, 5001)
    need = np.ones(tau.size)
    need[1000:1300] = 1.2  # a cluster from 1.0 s to 1.3 s
    need[4000] = 1.1  # a single sample at 4 s
    return ClockWarp.identity(5.0, 0.1).raised(tau, need, 0.995), tau, need


def test_identity_warp_changes_nothing():
    w = ClockWarp.identity(3.0, 0.1)
    tau = np.linspace(0.0, 3.0, 301)
    assert w.empty
    np.testing.assert_array_equal(w.forward(tau), tau)
    np.testing.assert_array_equal(w.inverse(tau), tau)
    k, k1, k2 = w.rates(tau)
    assert np.all(k == 1.0) and not np.any(k1) and not np.any(k2)


def test_raised_warp_slows_where_needed_only():
    w, tau, need = raised_warp()
    g = w.g(tau)[0]
    assert np.all(g[need > 1.0] >= need[need > 1.0] / 0.995 - 1e-12)
    far = (np.abs(tau - 1.15) > 0.6) & (np.abs(tau - 4.0) > 0.45)
    np.testing.assert_array_equal(g[far], 1.0)
    assert 1.8 < LATTICE_SUM < 1.85
    # what it costs: the delay is the integral of g - 1, well below a uniform slow-down
    delay = float(w.forward(tau[-1:])[0] - tau[-1])
    uniform = 5.0 * (1.2 / 0.995 - 1.0)
    assert 0.0 < delay < 0.2 * uniform


def test_warp_inverse_and_derivatives_are_exact():
    w, tau, _ = raised_warp()
    t = w.forward(tau)
    assert np.all(np.diff(t) > 0.0)
    np.testing.assert_allclose(w.inverse(t), tau, atol=1e-11)
    g, g1, g2 = w.g(tau)
    h = 1e-5
    np.testing.assert_allclose((w.forward(tau + h) - w.forward(tau - h)) / (2 * h), g, atol=1e-8)
    np.testing.assert_allclose((w.g(tau + h)[0] - w.g(tau - h)[0]) / (2 * h), g1, atol=1e-6)
    np.testing.assert_allclose((w.g(tau + h)[1] - w.g(tau - h)[1]) / (2 * h), g2, atol=1e-2)
    # chain rule of the executed clock: tau(t) and its first three derivatives
    tt = np.linspace(0.5, 4.5, 400)
    x = w.inverse(tt)
    k, k1, k2 = w.rates(x)
    d = 1e-4
    xs = [w.inverse(tt + j * d) for j in (-2, -1, 1, 2)]
    np.testing.assert_allclose((xs[2] - xs[1]) / (2 * d), k, atol=1e-7)
    np.testing.assert_allclose((xs[2] - 2 * x + xs[1]) / d**2, k1, atol=1e-4)
    third = (xs[3] - 2 * xs[2] + 2 * xs[1] - xs[0]) / (2 * d**3)
    np.testing.assert_allclose(third, k2, atol=2e-2)


def loops(n: int = 400) -> StrokeInput:
    """Joints 0 and 2 circle seven times along a smooth sweep: jerk exceeded in places."""
    u = np.linspace(0.0, 1.0, n)
    q = np.column_stack(
        [
            0.4 * np.sin(2 * u) + 0.08 * np.sin(14 * np.pi * u),
            0.5 * u,
            0.1 * np.sin(3 * u) + 0.08 * np.cos(14 * np.pi * u) - 0.08,
            -1.0 + 0.2 * u,
            0.05 * u,
            0.1 * np.cos(2 * u),
            0.3 * u,
        ]
    )
    a = np.array([[0.5, 0.2, 0.0], [0.0, 0.4, 0.1], [0.0, 0.0, 0.0]])
    return StrokeInput.from_positions(q, q[:, :3] @ a.T, np.ones(n, dtype=bool))


def test_local_slowdown_beats_the_uniform_one_within_the_limits(monkeypatch):
    params = TimingParams()
    warped = time_stroke(loops(), LIMITS, 0.25, params, segment=1)
    monkeypatch.setattr(strokes, "WARP_PASSES", 0)
    uniform = time_stroke(loops(), LIMITS, 0.25, params, segment=1)
    assert warped.report["warp"] > 0.0 and uniform.report["warp"] == 0.0
    assert warped.report["executed"] < 0.98 * uniform.report["executed"]
    # independent 1 kHz resampling of the warped piece: limits, continuity, rest at the ends
    (piece,) = warped.pieces
    t = np.arange(int(round(piece.duration / 1e-3)) + 1) * 1e-3
    _, qd, qdd, _ = piece.evaluate(t)
    assert np.all(np.abs(qd) <= LIMITS.velocity)
    assert np.all(np.abs(qdd) <= LIMITS.acceleration)
    assert np.all(np.abs(np.diff(qdd, axis=0)) / 1e-3 <= 1.001 * LIMITS.jerk)
    np.testing.assert_allclose(qd[[0, -1]], 0.0, atol=1e-9)
    np.testing.assert_allclose(qdd[[0, -1]], 0.0, atol=1e-9)
    assert warped.report["jerk_ratio"] <= 1.001


def test_no_warp_without_stroke_jerk_or_retimes():
    no_jerk = time_stroke(loops(), LIMITS, 0.25, TimingParams(stroke_jerk=False), segment=1)
    assert no_jerk.report["warp"] == 0.0
    few = time_stroke(loops(), LIMITS, 0.25, TimingParams(max_retimes=3), segment=1)
    assert few.report["warp"] == 0.0  # the last 3 re-timings stay uniform


def test_newton_step_values_equal_forward_and_g():
    # the inverse's shared lookup gives exactly forward() and g() (the plan's bytes rest on it)
    w, tau, _ = raised_warp()
    x = np.concatenate([tau, [-0.3, 5.7]])
    origin = float(w._integral(np.zeros(1))[0])
    at, g = w._forward_and_g(x, origin)
    assert np.array_equal(at, w.forward(x)) and np.array_equal(g, w.g(x)[0])


def test_slowdown_need_and_bump_sums_equal_numpy_reductions_bit_for_bit():
    # the fast column-by-column forms against the numpy reductions they replace (NaN, inf,
    # signed zeros, a zero limit), which the plans' bytes rest on
    from planner.timing.warp import _sum4, slowdown_need

    rng = np.random.default_rng(5)
    x = rng.normal(size=(3000, 8)) * 10.0 ** rng.integers(-5, 5, (3000, 8))
    x[::7, 3], x[::11, 2], x[::5, 1], x[::13, 0] = np.nan, np.inf, 0.0, -0.0
    lim = np.append(rng.uniform(0.5, 2.0, 7), np.inf)

    def reference(pd, pdd, pddd, vmax, amax, jmax, tol):
        with np.errstate(divide="ignore", invalid="ignore"):
            rv, ra, rj = (
                np.nan_to_num(np.abs(v) / np.broadcast_to(m, v.shape), nan=0.0).max(axis=1)
                for v, m in ((pd, vmax), (pdd, amax), (pddd, jmax))
            )
        over = (rv > 1.0 + tol) | (ra > 1.0 + tol) | (rj > 1.0 + tol)
        return np.where(over, np.maximum.reduce([rv, np.sqrt(ra), np.cbrt(rj)]), 1.0)

    zero = lim.copy()
    zero[2] = 0.0
    per_sample = np.broadcast_to(lim, x.shape) * 1.5
    for v in (lim, zero):
        args = (x, 2.0 * x, 3.0 * x, v, per_sample, lim, 1e-3)
        assert slowdown_need(*args).tobytes() == reference(*args).tobytes()
    terms = np.where(rng.random((4, 5000)) < 0.3, -0.0, rng.normal(size=(4, 5000)))
    assert _sum4(terms).tobytes() == terms.T.sum(axis=1).tobytes()
