"""Demonstrations as people give them: continuous rasters, mixed lifts, scrubbing in place.

Tests of extraction.reversals, extraction.scrubbing, extraction.continuous and
extraction.in_place, end to end through extract_pattern on seeded simulations.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from extraction import CleaningPattern, Demonstration, DemonstrationRejected, Surface
from extraction.extract import ExtractionParams, extract_pattern
from extraction.reversals import moving_average, split_legs
from extraction.scrubbing import autocorrelation, periodicity
from extraction.simulator import random_style_case, scribble_demo, simulate
from test_extract import SURFACE, synth_demo

P = ExtractionParams()


def test_moving_average_keeps_lines_and_uses_time():
    rng = np.random.default_rng(0)
    t = np.sort(rng.uniform(0.0, 10.0, 800))
    x = np.column_stack([2.0 * t + 1.0, -t])
    inner = (t > 1.0) & (t < 9.0)
    # interpolating the integral between irregular samples errs by a few mm on lines
    assert np.allclose(moving_average(t, x, 0.6)[inner], x[inner], atol=0.01)
    even = np.linspace(0.0, 10.0, 1001)
    line = 2.0 * even + 1.0
    assert np.allclose(moving_average(even, line, 0.6)[100:-100], line[100:-100], atol=1e-9)
    sine = np.sin(2 * np.pi * t)  # a whole period in the window averages out
    assert np.max(np.abs(moving_average(t, sine, 1.0)[inner])) < 0.02


def test_split_legs_of_a_raster():
    t = np.linspace(0.0, 12.0, 1201)
    u = 0.15 * (2 / np.pi) * np.arcsin(np.cos(2 * np.pi * t / 6.0))  # 4 legs of 0.30 m
    xy = np.column_stack([0.2 + 0.01 * t, 0.2 + u])
    legs = split_legs(t, xy, 0, len(t), P)
    assert len(legs.reversals) == 3
    assert len(legs.legs) == 4
    assert abs(legs.axis[1]) > 0.99
    for a, b in legs.legs:  # the turning ends are cut, most of the leg is kept
        assert 0.15 < np.ptp(xy[a:b, 1]) < 0.30 * (1 - P.reversal_trim) + 0.005


def test_periodicity_of_circles_and_of_a_travelling_loop():
    t = np.arange(0.0, 12.0, 0.01)
    circle = 0.03 * np.column_stack([np.cos(2 * np.pi * t / 1.2), np.sin(2 * np.pi * t / 1.2)])
    per = periodicity(t, circle, P)
    assert per.in_place and per.period == pytest.approx(1.2, abs=0.02)
    travel = circle + np.column_stack([0.05 * t / 1.2, 0 * t])  # 5 cm per loop
    moving = periodicity(t, travel, P)
    assert not moving.in_place and moving.progress_per_period == pytest.approx(0.05, rel=0.1)
    assert autocorrelation(circle)[0] == pytest.approx(1.0)


@pytest.mark.parametrize(
    "tool,style", [("sweeper", "straight"), ("sponge", "spiral"), ("scrubber", "zigzag")]
)
def test_continuous_raster(tool, style):
    sd = simulate(tool, seed=3, style=style, turns="contact")
    res = extract_pattern(sd.demonstration, sd.surface)
    pat, truth = res.pattern, sd.truth
    assert pat.repetitions == truth["repetitions"]
    assert pat.application_axis == truth["application_axis"]
    assert pat.application_sign == truth["application_sign"]
    assert pat.repetition_sign == truth["repetition_sign"]
    assert pat.tool_class == ("unidirectional" if style == "straight" else "omnidirectional")
    assert pat.diagnostics["alternating"]
    assert pat.diagnostics["lift_peaks"] == []
    (run,) = pat.diagnostics["contact_runs"]
    assert run["kind"] == "legs" and len(run["reversals"]) == truth["repetitions"] - 1
    assert all(len(r["xy"]) == 2 for r in run["reversals"])
    assert pat.repetition_spacing == pytest.approx(truth["repetition_spacing"], rel=0.1)


def test_mixed_lifts_and_continuous_turns():
    sd = simulate("sponge", seed=5, turns="mixed", repetitions=5)
    pat = extract_pattern(sd.demonstration, sd.surface).pattern
    assert pat.repetitions == 5
    kinds = [r["kind"] for r in pat.diagnostics["contact_runs"]]
    assert "legs" in kinds and len(kinds) > 1  # some lifts, some continuous
    assert len(pat.diagnostics["lift_peaks"]) == len(kinds) - 1


@pytest.mark.parametrize("style", ["spiral", "zigzag"])
def test_scrubbing_in_place(style, tmp_path):
    sd = simulate("sponge", seed=7, style=style, in_place=True)
    pat = extract_pattern(sd.demonstration, sd.surface).pattern
    assert pat.in_place and pat.spacing_source == "tool"
    assert pat.tool_class == "omnidirectional"
    ev = pat.diagnostics["in_place"]
    assert ev["period"] == pytest.approx(sd.truth["pattern"]["period_time"], rel=0.1)
    assert ev["progress_per_period"] < P.scrub_max_progress * ev["amplitude"]
    assert ev["periods"] >= P.scrub_min_periods
    # one period: it closes on itself, within a fraction of its size
    assert pat.diagnostics["period_closure"] < 0.3 * np.ptp(pat.points[:, :2], axis=0).max()
    back = CleaningPattern.from_dict(json.loads(json.dumps(pat.to_dict())))
    assert back.in_place and back.spacing_source == "tool"


def test_in_place_period_starts_at_a_turn_across():
    """The period begins at an extreme of the motion across its axis (a loop's side).

    Tiled, each repeat then starts and ends at its band's edge: a loop started in its
    middle left a corner of a small target uncovered (0.969 on a 0.15 x 0.18 m target).
    """
    for seed in (213, 234):  # the period that closed best began mid-loop (0.42, 0.53)
        sd = random_style_case(seed)
        assert sd.truth["kind"] == "in_place" and sd.truth["style"] == "spiral"
        pat = extract_pattern(sd.demonstration, sd.surface).pattern
        r = pat.points[:, 1]
        side = (r[0] - r.min()) / np.ptp(r)
        assert min(side, 1.0 - side) < 0.05, (seed, side)


def test_strokes_over_the_same_strip_are_learned():
    pat = extract_pattern(synth_demo(spacing=0.0, boustrophedon=True, style="spiral"), SURFACE)
    p = pat.pattern
    assert p.spacing_source == "tool" and p.diagnostics["same_strip"]
    assert p.repetitions == 4 and p.repetition_spacing > 0


def test_old_patterns_load_with_the_defaults():
    pat = extract_pattern(synth_demo(), SURFACE).pattern
    data = pat.to_dict()
    del data["in_place"], data["spacing_source"]
    back = CleaningPattern.from_dict(data)
    assert not back.in_place and back.spacing_source == "demonstration"


def test_scribbles_are_refused_with_advice():
    reasons = []
    # seed 3 (of the first 12) happens to look like a raster and is learned: 37 of 40 refused
    for seed in (0, 1, 2, 4, 5, 6):
        sd = scribble_demo(seed)
        with pytest.raises(DemonstrationRejected) as exc:
            extract_pattern(sd.demonstration, sd.surface)
        reasons.append(exc.value.reason)
        assert exc.value.advice
    assert "no_structure" in reasons
    assert set(reasons) <= {"no_structure", "too_few_strokes"}


def test_a_single_short_touch_is_refused():
    demo = synth_demo(strokes=1, length=0.02, speed=0.05)
    with pytest.raises(DemonstrationRejected) as exc:
        extract_pattern(demo, SURFACE)
    assert exc.value.reason == "too_few_strokes"


# ---- fast hand speeds (the simulator drags at about 0.08 m/s; people wipe faster) ------

FLAT = Surface(size=(0.5, 0.5), origin=(-0.1, -0.1, 0.0))


def _piecewise(knots: list[tuple[float, tuple[float, float, float]]], rate: float) -> tuple:
    """Times [s] and points (N, 3) [m] moving linearly between (duration, point) knots,
    from the first knot's point, sampled at ``rate`` [Hz]."""
    t_knots = np.cumsum([0.0] + [d for d, _ in knots[1:]])
    p_knots = np.array([p for _, p in knots], dtype=float)
    t = np.arange(0.0, t_knots[-1], 1.0 / rate)
    points = np.column_stack([np.interp(t, t_knots, p_knots[:, k]) for k in range(3)])
    return t, points


def _demo(t: np.ndarray, points: np.ndarray, noise: float = 2e-4) -> Demonstration:
    rng = np.random.default_rng(0)
    q = np.tile([0.0, 0.0, 0.0, 1.0], (t.size, 1))
    return Demonstration(t, points + rng.normal(0.0, noise, points.shape), q)


@pytest.mark.parametrize("leg_time", [0.6, 1.0, 1.5])
def test_a_fast_raster_without_lifts_is_learned(leg_time):
    """8 legs of 25 cm wiped back and forth without lifting, 0.6-1.5 s a leg (0.17-0.42
    m/s). Before, the bend's 1.5 s smoothing window covered a whole leg, averaged its
    ends together and left no chord: 'legs bend by inf of their length', refused."""
    knots = [(0.0, (0.0, 0.0, 0.06)), (0.5, (0.0, 0.0, 0.0))]
    for k in range(8):
        x = 0.25 if k % 2 == 0 else 0.0
        knots.append((leg_time, (x, 0.04 * k, 0.0)))
        if k < 7:
            knots.append((0.25, (x, 0.04 * (k + 1), 0.0)))
    knots.append((0.5, (knots[-1][1][0], 0.28, 0.06)))
    pat = extract_pattern(_demo(*_piecewise(knots, 100.0)), FLAT).pattern
    assert pat.repetitions == 8
    assert pat.application_axis == "x" and pat.diagnostics["alternating"]
    runs = pat.diagnostics["contact_runs"]
    assert [r["kind"] for r in runs] == ["legs"]
    assert max(runs[0]["leg_bends"]) < 0.05


def test_short_fast_strokes_count_their_whole_touch():
    """6 one-way strokes of 20 cm, each touching for 0.4 s (0.5 m/s), landing and leaving
    while moving. Before, the steadiness trim took the touch-down and the lift-off off the
    0.3 s minimum (the stroke counted 0.25 s) and every stroke was dropped: 'found 0
    contact stroke(s)'."""
    knots = [(0.0, (-0.05, 0.0, 0.05))]
    for k in range(6):
        y = 0.05 * k
        knots += [
            (0.6, (-0.05, y, 0.05)),
            (0.15, (0.0, y, 0.0)),
            (0.4, (0.2, y, 0.0)),
            (0.15, (0.25, y, 0.05)),
        ]
    knots.append((0.6, (-0.05, 0.3, 0.05)))
    pat = extract_pattern(_demo(*_piecewise(knots, 100.0)), FLAT).pattern
    assert pat.repetitions == 6
    assert pat.tool_class == "unidirectional" and pat.application_axis == "x"
    assert pat.application_sign == 1


def test_too_few_strokes_says_what_was_left_out():
    """Touches of 0.2 s are accidental: refused, and the message says why they were not
    strokes."""
    knots = [(0.0, (-0.05, 0.0, 0.05))]
    for k in range(4):
        y = 0.05 * k
        knots += [(0.6, (-0.05, y, 0.05)), (0.1, (0.0, y, 0.0)), (0.2, (0.1, y, 0.0))]
        knots += [(0.1, (0.15, y, 0.05))]
    with pytest.raises(DemonstrationRejected) as err:
        extract_pattern(_demo(*_piecewise(knots, 100.0)), FLAT)
    assert err.value.reason == "too_few_strokes"
    assert "left out" in str(err.value) and "contact shorter than 0.3 s" in str(err.value)
