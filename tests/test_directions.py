"""Tests of extraction.directions: line fits, PCA stroke angle, axes and signs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from extraction import DemonstrationRejected
from extraction.directions import (
    find_directions,
    line_slopes,
    neighbour_spacing,
    principal_angle,
    refine,
)
from extraction.extract import ExtractionParams, extract_pattern
from extraction.segmentation import segment
from test_extract import SURFACE, synth_demo

P = ExtractionParams()


def _seg(**kw):
    demo = synth_demo(**kw)
    return segment(demo.t, SURFACE.to_surface(demo.position), P)


def test_line_slopes_match_speed():
    seg = _seg(axis="y", sign=-1, speed=0.12, noise=0.0)
    slopes = line_slopes(seg)
    assert np.allclose(slopes[:, 1], -0.12, atol=0.01)
    assert np.allclose(slopes[:, 0], 0.0, atol=0.002)


@pytest.mark.parametrize(
    ("axis", "sign", "rep_sign"), [("x", 1, 1), ("x", -1, 1), ("y", 1, -1), ("y", -1, -1)]
)
def test_axes_and_signs(axis, sign, rep_sign):
    d = find_directions(_seg(axis=axis, sign=sign, rep_sign=rep_sign), P)
    assert (d.application_axis, d.application_sign) == (axis, sign)
    assert d.repetition_axis == ("y" if axis == "x" else "x")
    assert d.repetition_sign == rep_sign
    assert not d.alternating and np.all(d.stroke_signs == 1)
    assert np.all(np.diff(d.centrelines) == pytest.approx(0.06, abs=0.002))


def test_alternating_strokes_take_the_first_sign():
    d = find_directions(_seg(style="zigzag", boustrophedon=True, sign=-1, strokes=5), P)
    assert d.alternating
    assert d.application_sign == -1
    assert d.stroke_signs.tolist() == [1, -1, 1, -1, 1]


@pytest.mark.parametrize("angle", [0.6, -0.3])
def test_pca_angle_and_stroke_frame(angle):
    seg = _seg(axis="x", angle=angle, noise=0.0, spacing=0.05)
    assert principal_angle(seg) == pytest.approx(angle, abs=1e-3)
    d = find_directions(seg, P)
    assert d.rotation == pytest.approx(angle, abs=1e-3)
    assert d.off_axis_angle == pytest.approx(abs(angle), abs=1e-3)
    ar = d.to_stroke(seg.points[slice(*seg.applications[0]), :2])
    assert np.ptp(ar[:, 1]) < 1e-3  # straight strokes have constant r in the stroke frame
    assert np.all(np.diff(d.centrelines) == pytest.approx(0.05, abs=1e-3))


def test_off_axis_rejected_without_pca():
    seg = _seg(axis="y", angle=math.radians(35), spacing=0.05)
    with pytest.raises(DemonstrationRejected) as exc:
        find_directions(seg, ExtractionParams(use_pca=False))
    assert exc.value.reason == "strokes_off_axis"
    assert "strokes are 35° off the surface axes" in str(exc.value)
    d = find_directions(_seg(axis="y", angle=math.radians(4)), ExtractionParams(use_pca=False))
    assert d.rotation == 0.0 and d.application_axis == "y"


def test_strokes_over_the_same_strip_are_flagged():
    """Strokes shifted by less than min_repetition_spacing wipe one strip: legitimate."""
    d = find_directions(_seg(spacing=0.0), P)
    assert d.same_strip
    assert d.repetition_sign == 1
    assert not find_directions(_seg(spacing=0.06), P).same_strip


@pytest.mark.parametrize("order", [(0, 3, 1, 4, 2, 5), (0, 2, 1, 3, 5, 4), (5, 2, 4, 1, 3, 0)])
def test_strips_wiped_out_of_order_are_one_strip_apart(order):
    """The spacing is between neighbouring strips in space, not consecutive strokes."""
    demo = synth_demo(strokes=6, spacing=0.04, order=order)
    pattern = extract_pattern(demo, SURFACE, P).pattern
    assert pattern.repetition_spacing == pytest.approx(0.04, abs=2e-3)
    same = P.min_repetition_spacing
    assert neighbour_spacing(np.array([0.0, 0.12, 0.04, 0.16, 0.08]), same) == pytest.approx(0.04)
    assert neighbour_spacing(np.array([0.3]), same) == 0.0
    # an area wiped twice: strips 0-4, then 0-4 again (half the gaps are 0)
    twice = np.array([0.0, 0.04, 0.08, 0.12, 0.16] * 2) + np.arange(10) * 1e-4
    assert neighbour_spacing(twice, same) == pytest.approx(0.04, abs=1e-3)
    # three times (the half rule of strips against strokes must not call it one strip)
    thrice = np.array([0.0, 0.04, 0.08, 0.12] * 3) + np.arange(12) * 1e-4
    assert neighbour_spacing(thrice, same) == pytest.approx(0.04, abs=1e-3)
    # one strip again and again, one stray stroke (and one drifting 5.4 mm): one strip
    assert neighbour_spacing(np.array([0.0, 0.001, -0.001, 0.0005, 0.03]), same) == 0.0
    drift = np.array([0.0491, 0.0491, 0.0493, 0.0491, 0.0545, 0.1683])
    assert neighbour_spacing(drift, same) == 0.0
    # the first strip wiped three times, then two more evenly spaced: a raster, 4 cm
    first_thrice = np.array([0.049, 0.0499, 0.0508, 0.0907, 0.1287])
    assert neighbour_spacing(first_thrice, same) == pytest.approx(0.04, abs=2e-3)


def test_an_area_wiped_twice_keeps_its_spacing():
    demo = synth_demo(strokes=10, spacing=0.04, order=(0, 1, 2, 3, 4, 0, 1, 2, 3, 4))
    pattern = extract_pattern(demo, SURFACE, P).pattern
    assert pattern.spacing_source == "demonstration"
    assert pattern.repetition_spacing == pytest.approx(0.04, abs=2e-3)


def test_refine_turns_the_frame():
    seg = _seg(axis="x", noise=0.0)
    d = find_directions(seg, P)
    r = refine(d, seg, 0.1, P)
    assert float(r.e_a @ r.e_r) == pytest.approx(0.0, abs=1e-12)
    assert math.atan2(float(d.e_a @ r.e_r * -1), float(d.e_a @ r.e_a)) == pytest.approx(0.1)
    assert r.rotation == pytest.approx(d.rotation + 0.1, abs=1e-9)
