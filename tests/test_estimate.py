"""Tests of extraction.estimate: the training surface from the demonstration."""

from __future__ import annotations

import math

import numpy as np
import pytest

from extraction import Surface
from extraction.estimate import _min_area_rectangle, estimate_surface
from extraction.extract import ExtractionParams
from test_extract import synth_demo

P = ExtractionParams()


def test_min_area_rectangle_recovers_a_rotated_box():
    rng = np.random.default_rng(1)
    uv = rng.uniform([0, 0], [0.4, 0.2], (400, 2))
    uv = np.vstack([uv, [[0, 0], [0.4, 0], [0.4, 0.2], [0, 0.2]]])
    ang = 0.3
    rot = np.array([[math.cos(ang), -math.sin(ang)], [math.sin(ang), math.cos(ang)]])
    got, lo, hi = _min_area_rectangle(uv @ rot.T + [1.0, 2.0])
    assert got == pytest.approx(ang, abs=1e-9)
    assert hi - lo == pytest.approx([0.4, 0.2], abs=1e-9)
    # a box nearer 90 degrees is folded to the edge closest to x
    got, lo, hi = _min_area_rectangle(uv @ np.array([[0.0, -1.0], [1.0, 0.0]]).T)
    assert got == pytest.approx(0.0, abs=1e-9)
    assert hi - lo == pytest.approx([0.2, 0.4], abs=1e-9)


@pytest.mark.parametrize(
    "surface",
    [
        Surface(size=(0.45, 0.30), origin=(0.40, -0.55, 0.72), yaw=0.2),
        Surface(size=(0.5, 0.4), origin=(0.3, -0.2, 0.8), yaw=-0.1, normal=(0.1, -0.05, 1.0)),
    ],
)
def test_plane_and_extents(surface):
    demo = synth_demo(style="spiral", surface=surface, strokes=4, seed=3)
    est = estimate_surface(demo.t, demo.position, P)
    assert np.allclose(est.normal, surface.normal, atol=0.005)
    assert est.fit_rms < 0.001  # sensor noise is 0.5 mm
    assert est.contact_samples > len(demo) // 3
    # every contact sample lies on the estimated surface
    pts = est.surface.to_surface(demo.position)
    low = np.abs(pts[:, 2]) < 0.003
    assert np.all(est.surface.contains(pts[low], tol=1e-9))
    # the strokes run along the true axes, so the estimated yaw matches the true one
    assert est.surface.yaw == pytest.approx(surface.yaw, abs=0.02)
    assert est.to_dict()["fit_rms"] == round(est.fit_rms, 9)


def test_two_narrow_strokes_keep_the_normal_up():
    # two straight strokes: the first stroke's vertical side plane holds many samples
    demo = synth_demo(strokes=2, spacing=0.2, lift=0.10, seed=4)
    est = estimate_surface(demo.t, demo.position, P)
    assert est.normal[2] > 0.999
