"""scripts/timing_decomposition.py: its per-cause split adds up to what time_stroke executes,
and its jerk-limited LP estimate is no faster than TOPP-RA and slows with the jerk limit."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from planner.timing import Limits, StrokeInput, TimingParams, time_stroke
from planner.timing import strokes as st

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))

import timing_decomposition as td  # noqa: E402

NAMES = tuple(f"j{i}" for i in range(7))
ACC = np.array([1.5, 1.5, 2.0, 2.0, 3.0, 3.0, 3.0])
LIMITS = Limits(NAMES, np.array([2.0, 2.0, 2.0, 2.0, 3.0, 3.0, 3.0]), ACC, 10.0 * ACC)
A = np.array([[0.5, 0.2, 0.0], [0.0, 0.4, 0.1], [0.0, 0.0, 0.0]])


def looped(n: int) -> StrokeInput:
    """Joint 0 reverses twice (a zigzag: three pieces), the others bend smoothly."""
    u = np.linspace(0.0, 1.0, n)
    q = np.column_stack(
        [
            0.3 * np.abs(((u * 3.0) % 2.0) - 1.0),
            0.05 * u,
            0.1 * np.sin(3 * u),
            -1.0 + 0.2 * u,
            0.05 * u,
            0.1 * np.cos(2 * u),
            0.3 * u,
        ]
    )
    return StrokeInput.from_positions(q, q[:, :3] @ A.T, np.ones(n, dtype=bool))


def test_split_adds_up_to_the_executed_stroke():
    stroke, params = looped(61), TimingParams()
    timing = time_stroke(stroke, LIMITS, 0.5, params, 1)
    parts = td.pieces_of(stroke, params)
    assert len(parts) == timing.report["pieces"] > 1
    total = 0.0
    for j, (q, sigma, contact) in enumerate(parts):
        seg, info = st._time_piece(q, sigma, contact, LIMITS, 0.5, params, 1, j)
        cause = td.split(info)
        assert set(cause) == set(td.CAUSES)
        assert cause["ramp"] > 0.0 and cause["optimum"] > 0.0
        np.testing.assert_allclose(sum(cause.values()), seg.duration, rtol=1e-9)
        total += seg.duration
    np.testing.assert_allclose(total, timing.report["executed"], rtol=1e-12)


def test_jerk_lp_is_no_faster_than_the_optimum_and_slows_with_the_jerk_limit():
    stroke, params = looped(61), TimingParams()
    q, sigma, contact = td.pieces_of(stroke, params)[0]
    _, info = st._time_piece(q, sigma, contact, LIMITS, 0.5, params, 1, 0)
    soft = Limits(NAMES, LIMITS.velocity, ACC, ACC)  # a tenth of the jerk limits
    for signed in (True, False):
        # the LP's acceleration rows are TOPP-RA's up to its discretization: no faster
        # than it (within 2 %); a tenth of the jerk limit makes the piece clearly slower
        estimate = td.jerk_lp(q, sigma, LIMITS, 0.5, params, signed=signed)
        assert 0.98 * info["optimum"] < estimate < 2.0 * info["optimum"]
        assert td.jerk_lp(q, sigma, soft, 0.5, params, signed=signed) > 1.05 * estimate


def test_overrides_are_typed():
    out = td.parse_overrides(["geometric_jerk_share=0.7", "max_retimes=9", "stroke_jerk=false"])
    assert out == {"geometric_jerk_share": 0.7, "max_retimes": 9, "stroke_jerk": False}
