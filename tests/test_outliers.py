"""Tests of extraction.outliers: tracking outliers replaced before extraction."""

from __future__ import annotations

import numpy as np
import pytest

from extraction.demonstration import Demonstration
from extraction.extract import ExtractionParams, extract_pattern
from extraction.outliers import find_outliers, replace_outliers
from test_extract import SURFACE, synth_demo

P = ExtractionParams()


def _with_jump(demo: Demonstration, at: int, offset, samples: int = 1) -> Demonstration:
    p = np.array(demo.position)
    p[at : at + samples] += offset
    return Demonstration(demo.t, p, demo.orientation, extras=demo.extras)


def _middle_of_stroke(demo: Demonstration, k: int = 1) -> int:
    seg = extract_pattern(demo, SURFACE, P).segmentation
    a0, a1 = seg.applications[k]
    return (a0 + a1) // 2


def test_a_marker_swap_in_z_is_no_lift_off():
    """One frame 20 cm up mid-stroke split the stroke (5 strokes found as 6)."""
    demo = synth_demo(strokes=5, spacing=0.04, lift=0.03, seed=1)
    at = _middle_of_stroke(demo)
    bad = _with_jump(demo, at, [0.0, 0.0, 0.2])
    result = extract_pattern(bad, SURFACE, P)
    assert result.pattern.repetitions == 5
    assert result.pattern.diagnostics["tracking_outliers"]["replaced"] == [
        {"range": [at, at + 1], "time": round(float(demo.t[at]), 6)}
    ]
    # switched off, the frame is a lift-off
    off = extract_pattern(bad, SURFACE, ExtractionParams(outlier_max_samples=0))
    assert off.pattern.repetitions == 6


@pytest.mark.parametrize("samples", [1, 2, 3])
def test_runs_up_to_outlier_max_samples_are_replaced(samples):
    demo = synth_demo(strokes=3, seed=2)
    at = _middle_of_stroke(demo)
    bad = _with_jump(demo, at, [0.15, 0.0, 0.0], samples)
    found = find_outliers(bad.t, bad.position, P)
    assert found.runs == ((at, at + samples),)
    fixed, _ = replace_outliers(bad, P)
    # replaced by the line between the samples around the run: back on the motion
    assert np.max(np.abs(fixed.position - demo.position)) < 0.005
    np.testing.assert_array_equal(fixed.orientation[at], bad.orientation[at - 1])
    # a longer excursion is motion
    longer = _with_jump(demo, at, [0.15, 0.0, 0.0], P.outlier_max_samples + 1)
    assert find_outliers(longer.t, longer.position, P).runs == ()


def test_fast_real_motion_and_noise_are_not_outliers():
    """A step that is not taken back, and 3 mm noise at 1 kHz, stay as recorded."""
    demo = synth_demo(strokes=3, seed=3, rate=1000.0, noise=0.003)
    assert find_outliers(demo.t, demo.position, P).runs == ()
    at = _middle_of_stroke(demo)
    p = np.array(demo.position)
    p[at:] += [0.0, 0.0, 0.2]  # a jump that stays (a new frame), not an outlier
    assert find_outliers(demo.t, p, P).runs == ()
    same, found = replace_outliers(demo, P)
    assert same is demo and found.runs == ()


def test_outlier_parameters_are_checked():
    with pytest.raises(Exception, match="outlier_speed"):
        ExtractionParams(outlier_speed=0.0)
    with pytest.raises(Exception, match="outlier_max_samples"):
        ExtractionParams(outlier_max_samples=101)


def test_a_flickering_marker_is_replaced_run_by_run():
    """Swapped at samples 10, 12 and 14, good at 11 and 13: three runs, and the good
    samples between them stay where they are (the step back out of a run is no jump in)."""
    t = np.arange(30) * 0.01
    p = np.column_stack([np.linspace(0.0, 0.045, 30), np.zeros(30), np.zeros(30)])
    bad = p.copy()
    bad[[10, 12, 14], 2] += 0.20
    assert find_outliers(t, bad, P).runs == ((10, 11), (12, 13), (14, 15))
    demo = Demonstration(t, bad, np.tile([0.0, 0.0, 0.0, 1.0], (30, 1)))
    fixed, _ = replace_outliers(demo, P)
    np.testing.assert_allclose(fixed.position, p, atol=1e-12)


@pytest.mark.parametrize("at", [0, -1])
def test_a_wrong_first_or_last_sample_is_held_at_its_neighbour(at):
    t = np.arange(30) * 0.01
    p = np.column_stack([np.linspace(0.0, 0.045, 30), np.zeros(30), np.zeros(30)])
    bad = p.copy()
    bad[at] += [0.3, 0.3, 0.0]
    n = len(t)
    run = (0, 1) if at == 0 else (n - 1, n)
    assert find_outliers(t, bad, P).runs == (run,)
    fixed, _ = replace_outliers(Demonstration(t, bad, np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))), P)
    neighbour = 1 if at == 0 else n - 2
    np.testing.assert_array_equal(fixed.position[at], p[neighbour])
