"""Tests of extraction.segmentation: lift peaks, repetitions, entry/exit trimming."""

from __future__ import annotations

import numpy as np
import pytest

from extraction import Demonstration, DemonstrationRejected
from extraction.extract import ExtractionParams
from extraction.segmentation import SHORTER_RUN, segment, window_slope
from test_extract import SURFACE, synth_demo

P = ExtractionParams()


def _seg(demo: Demonstration, params: ExtractionParams = P):
    return segment(demo.t, SURFACE.to_surface(demo.position), params)


def test_window_slope_uses_time_not_index():
    rng = np.random.default_rng(0)
    t = np.sort(rng.uniform(0.0, 10.0, 500))
    z = 0.03 * t - 0.1
    assert np.allclose(window_slope(t, z, 0.2), 0.03)
    # a step: the slope is large only within half a window of it
    z = np.where(t > 5.0, 0.05, 0.0)
    s = window_slope(t, z, 0.2)
    assert np.all(s[np.abs(t - 5.0) > 0.1 + np.diff(t).max()] == 0.0)
    assert s.max() > 0.2


@pytest.mark.parametrize("irregular", [False, True])
def test_strokes_and_trimming(irregular):
    seg = _seg(synth_demo(strokes=5, irregular=irregular, seed=2))
    assert seg.strokes == 5
    assert len(seg.lift_peaks) >= 4
    for (r0, r1), (a0, a1) in zip(seg.repetitions, seg.applications, strict=True):
        assert r0 <= a0 < a1 <= r1
        z = seg.points[a0:a1, 2]
        assert np.all(np.abs(z) <= P.contact_height)
        # entry and exit are cut: the samples just outside move in z or are in the air
        assert a0 == r0 or abs(seg.z_slope[a0 - 1]) > P.slope_threshold or not seg.contact[a0 - 1]
        assert a1 == r1 or abs(seg.z_slope[a1]) > P.slope_threshold or not seg.contact[a1]
    # every lift peak lies between two applications
    ends = [a1 for _, a1 in seg.applications]
    starts = [a0 for a0, _ in seg.applications]
    for k in range(4):
        assert np.any((seg.lift_peaks >= ends[k]) & (seg.lift_peaks < starts[k + 1]))


def test_applications_cover_the_stroke():
    seg = _seg(synth_demo(strokes=3, noise=0.0, length=0.30, axis="x"))
    for a0, a1 in seg.applications:
        extent = np.ptp(seg.points[a0:a1, 0])
        assert 0.25 < extent <= 0.30 + 1e-9  # most of the 0.30 m stroke survives the trim


def test_short_touch_is_dropped():
    demo = synth_demo(strokes=3, noise=0.0, seed=1)
    pts = SURFACE.to_surface(demo.position)
    # a 0.1 s touch in the middle of the first transfer in the air
    first_end = segment(demo.t, pts, P).applications[0][1]
    air = np.flatnonzero((pts[:, 2] > 0.04) & (np.arange(len(pts)) > first_end))[:1]
    i = int(air[0]) + 40
    pts[i - 5 : i + 5, 2] = 0.0
    seg = segment(demo.t, pts, P)
    assert seg.strokes == 3
    assert any("shorter" in why for *_, why in seg.dropped)


def test_reject_no_contact():
    demo = synth_demo()
    pts = SURFACE.to_surface(demo.position) + [0.0, 0.0, 0.03]
    with pytest.raises(DemonstrationRejected) as exc:
        segment(demo.t, pts, P)
    assert exc.value.reason == "no_contact"


def test_reject_single_stroke():
    with pytest.raises(DemonstrationRejected) as exc:
        _seg(synth_demo(strokes=1))
    assert exc.value.reason == "too_few_strokes"


def test_reject_attempted_lifts_that_stay_in_contact():
    """One straight stroke with two 7 mm bumps (attempted lifts, under the 8 mm floor)."""
    demo = synth_demo(strokes=1, length=0.40, speed=0.05, noise=0.0)
    pts = SURFACE.to_surface(demo.position)
    a0, a1 = _seg_one(demo)
    for c in (a0 + (a1 - a0) // 3, a0 + 2 * (a1 - a0) // 3):
        x = np.linspace(-1.0, 1.0, 61)
        pts[c - 30 : c + 31, 2] += 0.007 * np.cos(0.5 * np.pi * x) ** 2
    with pytest.raises(DemonstrationRejected) as exc:
        segment(demo.t, pts, P)
    assert exc.value.reason == "no_lift"
    assert "lift the tool at least 2 cm between repetitions" in exc.value.advice


def _seg_one(demo: Demonstration) -> tuple[int, int]:
    """The contact run of a one-stroke demonstration (which segment refuses)."""
    pts = SURFACE.to_surface(demo.position)
    idx = np.flatnonzero(np.abs(pts[:, 2]) <= P.contact_height)
    return int(idx[0]), int(idx[-1]) + 1


def test_lift_threshold_is_a_parameter():
    demo = synth_demo(strokes=3, lift=0.03)
    assert _seg(demo).strokes == 3
    with pytest.raises(DemonstrationRejected):
        _seg(demo, ExtractionParams(lift_min_height=0.05))


def _with_bumps(demo: Demonstration, height: float) -> np.ndarray:
    """Surface-frame samples with a smooth ``height`` bump in the middle of every stroke."""
    pts = SURFACE.to_surface(demo.position)
    seg = _seg(demo)
    for a0, a1 in seg.applications:
        n = a1 - a0
        mid, half = a0 + n // 2, max(n // 8, 3)
        x = np.linspace(-1.0, 1.0, 2 * half + 1)
        pts[mid - half : mid + half + 1, 2] += height * np.cos(0.5 * np.pi * x) ** 2
    return pts


def test_contact_bump_is_not_a_lift_when_the_lifts_are_high():
    """The issue's case: 1.5 cm bumps on a curved part, 30 cm lifts, 3 strokes (not 5)."""
    demo = synth_demo(strokes=3, lift=0.30, seed=4)
    pts = _with_bumps(demo, 0.015)
    seg = segment(demo.t, pts, P)
    assert seg.strokes == 3
    assert seg.lifts.threshold == pytest.approx(P.lift_relative_prominence * seg.lifts.reference)
    assert len(seg.lifts.rejected) == 3  # the bumps: candidates, judged too small
    # the same bumps with a fixed threshold below them split every stroke
    fixed = ExtractionParams(lift_relative_prominence=0.0)
    assert segment(demo.t, pts, fixed).strokes > 3


@pytest.mark.parametrize(("height", "noise"), [(0.025, 0.002), (0.027, 0.002), (0.03, 0.001)])
def test_bumps_over_lift_clear_height_wiped_through_are_no_lifts(height, noise):
    """2.5-3 cm bumps (with noise, over the 3 cm lift_clear_height) beside 35 cm lifts: the
    stroke carries on through them, so they do not split it (a review split 6 into 10-12)."""
    demo = synth_demo(strokes=3, lift=0.35, seed=4, noise=noise)
    pts = _with_bumps(demo, height)
    seg = segment(demo.t, pts, P)
    assert seg.strokes == 3


def test_low_lifts_count_beside_one_high_lift():
    """6 strokes with 3.5 cm lifts and one 30 cm lift: every lift counts (not 2 strokes)."""
    demo = synth_demo(strokes=6, lift=0.035, seed=7)
    pts = SURFACE.to_surface(demo.position)
    apps = _seg(demo).applications
    a, b = apps[2][1], apps[3][0]  # the third lift, raised to 30 cm
    pts[a:b, 2] += 0.265 * np.sin(np.linspace(0.0, np.pi, b - a)) ** 2
    seg = segment(demo.t, pts, P)
    assert seg.strokes == 6
    assert not seg.lifts.rejected.size and seg.lifts.threshold > P.lift_clear_height
    # without the cap, the 3.5 cm lifts are under 0.15 x 30 cm; strokes are lost, and
    # the contacts left out between the lifts kept are listed
    uncapped = segment(demo.t, pts, ExtractionParams(lift_clear_height=1.0))
    assert uncapped.strokes < 6
    assert any(why == SHORTER_RUN for _, _, why in uncapped.dropped)


def test_one_centimetre_lifts_count_in_a_clean_recording():
    demo = synth_demo(strokes=4, lift=0.012, noise=0.0005, seed=5)
    seg = _seg(demo)
    assert seg.strokes == 4
    assert seg.lifts.threshold == P.lift_min_height
    assert 0.0002 < seg.lifts.noise < 0.001  # the 0.5 mm sensor noise, measured


def test_noisy_contact_raises_the_lift_floor():
    demo = synth_demo(strokes=3, lift=0.05, noise=0.003, seed=6)
    seg = _seg(demo, ExtractionParams(contact_height=0.02))
    assert seg.lifts.floor == pytest.approx(P.lift_noise_factor * seg.lifts.noise)
    assert seg.lifts.floor > P.lift_min_height


def _strokes_with_returns(heights, noise=0.0005, seed=0):
    """Surface-frame samples at 100 Hz: strokes of 0.2 m along +x at 0.1 m/s, 4 cm apart,
    each return rising diagonally (moving back while it climbs) to ``heights[k]`` [m]."""
    rng = np.random.default_rng(seed)
    parts = []
    for k in range(len(heights) + 1):
        s = np.linspace(0.0, 1.0, 201)
        parts.append(np.column_stack([0.2 * s, np.full_like(s, 0.04 * k), np.zeros_like(s)]))
        if k < len(heights):
            u = np.linspace(0.0, 1.0, 151)[1:-1]
            x = 0.2 * (1.0 - u)
            y = 0.04 * (k + u)
            parts.append(np.column_stack([x, y, heights[k] * np.sin(np.pi * u) ** 2]))
    pts = np.vstack(parts)
    pts += rng.normal(0.0, noise, pts.shape)
    return np.arange(len(pts)) / 100.0, pts


@pytest.mark.parametrize("noise", [0.0005, 0.003])
def test_diagonal_low_returns_beside_one_high_lift_are_lifts(noise):
    """The returns climb while moving back (a slow, diagonal rise): the motion on the
    surface before and after them turns back, so each 3.5 cm return is a lift beside
    the one 30 cm lift (a version that looked at the rise itself found 2 strokes)."""
    t, pts = _strokes_with_returns([0.035, 0.035, 0.30, 0.035, 0.035], noise)
    seg = segment(t, pts, P)
    assert seg.strokes == 6
    assert not seg.lifts.rejected.size


def test_a_clear_lift_between_raster_blocks_is_a_lift():
    """Two continuous legs out and back, a 3.5 cm lift to the next block, one 30 cm lift:
    the legs' net motion points along the lift, but their ends next to it turn back (the
    whole runs alone took the lift for a bump wiped through and dropped a block)."""
    rng = np.random.default_rng(3)
    parts, y = [], 0.0
    for block in range(3):
        for leg in range(2):
            s = np.linspace(0.0, 1.0, 301)
            x = 0.3 * (s if leg == 0 else 1.0 - s)
            parts.append(np.column_stack([x, np.full_like(s, y), np.zeros_like(s)]))
            y += 0.02
        if block < 2:
            u = np.linspace(0.0, 1.0, 101)[1:-1]
            h = 0.30 if block == 0 else 0.035
            parts.append(
                np.column_stack([np.zeros_like(u), y - 0.02 + 0.02 * u, h * np.sin(np.pi * u) ** 2])
            )
    pts = np.vstack(parts) + rng.normal(0.0, 0.0005, (sum(len(p) for p in parts), 3))
    t = np.arange(len(pts)) / 100.0
    seg = segment(t, pts, P)
    assert seg.strokes == 6
