"""Tests of extraction.find_pattern: the paper's Algorithm 1 (FINDCP) and 2 (REJECT)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from extraction import DemonstrationRejected
from extraction.extract import ExtractionParams
from extraction.find_pattern import (
    Candidate,
    Stroke,
    cycle_candidates,
    filter_repetitions,
    find_cleaning_pattern,
    middle_portion,
    moving_clock,
    reject,
    variance_outliers,
)

P = ExtractionParams()


def stroke(index=0, *, style="straight", direction=1, z=0.0, duration=4.0, amp=0.02,
           period=1.0, rate=100.0, r0=0.0, start=0) -> Stroke:  # fmt: skip
    """A stroke at 0.1 m/s along a (times ``direction``), straight or looping across."""
    t = np.arange(int(duration * rate)) / rate
    a = direction * 0.1 * t
    r = np.zeros_like(t) + r0
    w = 2 * math.pi / period
    if style == "spiral":
        a = a + direction * amp * (1 - np.cos(w * t))
        r = r + amp * np.sin(w * t)
    elif style == "zigzag":
        r = r + amp * (2 / math.pi) * np.arcsin(np.sin(w * t))
    return Stroke(index, start, t, np.column_stack([a, r, np.full_like(t, z)]), direction)


def _cand(d=0.05, var_a=1e-4, var_r=1e-4) -> Candidate:
    return Candidate(0, 0, 10, "cycle", d, 0.0, 0.0, var_a, var_r)


def test_reject_algorithm_2():
    assert reject(_cand(0.05), P) == ""
    assert reject(_cand(-0.05), P).startswith("wrong sign")
    assert reject(_cand(0.001), P).startswith("zero displacement")
    assert reject(_cand(-0.001), P).startswith("zero displacement")


def test_variance_outliers():
    cands = [_cand(var_a=1e-4 * (1 + 0.01 * k)) for k in range(6)] + [_cand(var_a=5e-4)]
    why = variance_outliers(cands, P)
    assert why[:6] == [""] * 6 and why[6].startswith("variance outlier: var_a")
    cands = [_cand(var_r=2e-4)] + [_cand() for _ in range(4)]
    assert variance_outliers(cands, P)[0].startswith("variance outlier: var_r")
    assert variance_outliers([_cand(), _cand(var_a=1.0)], P) == ["", ""]  # too few to judge


def test_cycle_candidates_are_full_cycles():
    s = stroke(style="zigzag", duration=5.0)
    cands = cycle_candidates(s, P.peak_prominence)
    assert len(cands) == 8  # 5 maxima and 5 minima -> 4 + 4 cycles
    for c in cands:
        assert c.kind == "cycle"
        assert c.a_displacement == pytest.approx(0.1, abs=0.002)
        assert c.r_offset < 1e-3
    assert cycle_candidates(stroke(), P.peak_prominence) == []


def test_middle_portion_is_centred_in_time():
    s = stroke(duration=4.0, start=100)
    c = middle_portion(s, 0.5)
    assert c.kind == "middle"
    assert (c.start, c.stop) == (200, 400)
    assert c.a_displacement == pytest.approx(0.2, abs=0.002)


def test_a_pause_mid_stroke_does_not_count_in_the_middle_portion():
    """A 2 s stop halfway along a 4 s stroke: the middle is that of the motion (0.2 m
    around the stop), not the stop (0.1 m of a 0.4 m stroke, 3 cm in a review's case)."""
    base = stroke(duration=4.0)
    t, arz = base.t, base.arz
    half = len(t) // 2
    paused_t = np.concatenate([t[:half], t[half:] + 2.0])
    stop = np.arange(1, 200) / 100.0 + t[half - 1]  # 2 s at rest, where the stroke stopped
    times = np.sort(np.concatenate([paused_t, stop]))
    a = np.interp(times, np.concatenate([t[:half], t[half:] + 2.0]), arz[:, 0])
    a[(times > t[half - 1]) & (times < t[half] + 2.0)] = arz[half - 1, 0]
    paused = Stroke(0, 0, times, np.column_stack([a, np.zeros((len(times), 2))]), 1)
    c = middle_portion(paused, 0.5, P)
    assert c.a_displacement == pytest.approx(0.2, abs=0.01)  # was 0.1 before
    # the clock that stops: no time passes during the stop, and it runs elsewhere
    clock = moving_clock(paused, P.pause_speed, P.pause_duration, P.slope_window)
    assert t[-1] <= clock[-1] <= t[-1] + P.slope_window
    # a stop shorter than pause_duration keeps the clock going
    assert moving_clock(base)[-1] == pytest.approx(t[-1])
    # 2 mm of sensor noise: the speed is that of averaged positions, the pause still found
    rng = np.random.default_rng(0)
    noisy_arz = paused.arz + np.column_stack(
        [rng.normal(0, 0.002, (len(times), 2)), np.zeros(len(times))]
    )
    noisy = Stroke(0, 0, times, noisy_arz, 1)
    assert middle_portion(noisy, 0.5, P).a_displacement == pytest.approx(0.2, abs=0.015)


def test_a_slow_stroke_is_no_pause():
    """A whole stroke at 1.2 cm/s (under pause_speed) keeps its clock: the middle half."""
    t = np.arange(2500) / 100.0
    arz = np.column_stack([0.012 * t, np.zeros((len(t), 2))])
    slow = Stroke(0, 0, t, arz, 1)
    np.testing.assert_allclose(moving_clock(slow, P.pause_speed, P.pause_duration), t)
    assert middle_portion(slow, 0.5, P).a_displacement == pytest.approx(0.15, abs=0.002)


def test_filter_repetitions():
    strokes = [stroke(0), stroke(1, z=0.008), stroke(2, duration=9.0), stroke(3)]
    why = filter_repetitions(strokes, P)
    assert why[0] == "" and why[3] == ""
    assert "median height" in why[1]
    assert "lasts" in why[2]


def test_find_cp_unidirectional():
    strokes = [stroke(k, r0=0.06 * k, start=1000 * k) for k in range(3)]
    choice = find_cleaning_pattern(strokes, P)
    assert choice.tool_class == "unidirectional"
    assert choice.chosen.kind == "middle"
    assert np.allclose(choice.points[0], 0.0)
    assert choice.points[-1, 0] == pytest.approx(0.2, abs=0.002)
    assert len(choice.candidates) == 3


@pytest.mark.parametrize("style", ["spiral", "zigzag"])
def test_find_cp_omni_picks_the_closing_cycle(style):
    strokes = [stroke(k, style=style, r0=0.06 * k, start=1000 * k) for k in range(3)]
    # the middle stroke drifts across: its cycles do not close
    drift = strokes[1].arz.copy()
    drift[:, 1] += 0.004 * strokes[1].t
    strokes[1] = dataclasses.replace(strokes[1], arz=drift)
    choice = find_cleaning_pattern(strokes, P)
    assert choice.tool_class == "omnidirectional"
    assert choice.chosen.kind == "cycle" and choice.chosen.repetition != 1
    assert abs(choice.points[-1, 1]) < 1e-3
    assert choice.points[-1, 0] == pytest.approx(0.1, abs=0.003)
    assert choice.cross_motion == pytest.approx(0.04, abs=0.01)


def test_reversed_stroke_pattern_is_mirrored_to_progress_along_a():
    strokes = [
        stroke(0, style="spiral", direction=-1),
        stroke(1, style="spiral", direction=-1, r0=0.06),
    ]
    choice = find_cleaning_pattern(strokes, P)
    assert choice.points[-1, 0] > 0.09
    assert all(c.status != "rejected" for c in choice.candidates)


def test_wrong_direction_candidates_are_rejected():
    good = stroke(0, style="spiral")
    # a stroke that claims +a but loops backward: every cycle has the wrong sign
    bad = stroke(1, style="spiral", direction=-1, r0=0.06)
    bad = dataclasses.replace(bad, direction=1)
    choice = find_cleaning_pattern([good, bad], P)
    reasons = {c.reason.split(":")[0] for c in choice.candidates if c.repetition == 1}
    assert reasons == {"wrong sign"}
    assert choice.chosen.repetition == 0


def test_no_valid_candidate_raises():
    strokes = [stroke(k, r0=0.06 * k) for k in range(3)]
    with pytest.raises(DemonstrationRejected) as exc:
        find_cleaning_pattern(strokes, dataclasses.replace(P, zero_displacement_tolerance=1.0))
    assert exc.value.reason == "no_valid_pattern"
