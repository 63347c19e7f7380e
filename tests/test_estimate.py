"""Tests of extraction.estimate: the training surface from the demonstration."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from extraction import Surface
from extraction.estimate import _min_area_rectangle, estimate_surface
from extraction.extract import ExtractionParams, extract_pattern
from test_extract import SURFACE, synth_demo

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


def test_tool_axes_are_the_contact_frames_z():
    from scipy.spatial.transform import Rotation

    from extraction.tool_axis import tool_axes

    rot = Rotation.from_rotvec(np.random.default_rng(2).normal(0.0, 1.0, (50, 3)))
    assert np.allclose(tool_axes(rot.as_quat()), rot.as_matrix()[:, :, 2], atol=1e-12)


def _angle_to(est, surface) -> float:
    n = np.asarray(surface.normal, dtype=float)
    return math.degrees(math.acos(min(1.0, abs(float(est.normal @ n)) / np.linalg.norm(n))))


def test_scrub_in_place_table_not_the_vertical_plane_of_its_lifts():
    """One spot scrubbed back and forth, lifted in and out: the vertical plane through
    the scrub line holds more motion than the table (its descents and lifts), but the
    tool was held upright: with the tool axes the table wins; without, it does not."""
    from extraction.simulator import random_style_case

    case = random_style_case(168)
    assert case.truth["kind"] == "in_place"
    d = case.demonstration
    assert _angle_to(estimate_surface(d.t, d.position, P, d.orientation), case.surface) < 3.0
    blind = estimate_surface(d.t, d.position, dataclasses.replace(P, estimate_axis_weight=0.0))
    assert _angle_to(blind, case.surface) > 60.0


def test_small_spot_plane_is_not_tilted_by_descents():
    """The refit weighs each sample by how far it moves along the plane: the ends of the
    descents onto a 7 cm scrubbed spot (inside the contact band, moving along the
    normal) used to tilt its plane by 46 degrees; 2.5 remain (pressing varies by +-1 mm)."""
    from extraction.simulator import random_style_case

    case = random_style_case(282)
    d = case.demonstration
    est = estimate_surface(d.t, d.position, P)  # positions alone: a 1 x 6 cm spot
    assert _angle_to(est, case.surface) < 3.0
    assert est.fit_rms < 0.002  # descents' ends inside the band count in the RMS


def test_placeholder_orientation_is_ignored_on_a_wall():
    """A constant orientation column (identity quaternions for a position-only recording)
    says nothing: a wall is still found by its motion, as with no orientation."""
    from extraction.simulator import random_surface_case

    case = random_surface_case(105)
    assert case.truth["kind"] == "wall"
    d = case.demonstration
    ident = np.tile([0.0, 0.0, 0.0, 1.0], (len(d.t), 1))
    for ori in (ident, None, d.orientation):
        assert _angle_to(estimate_surface(d.t, d.position, P, ori), case.surface) < 2.0


def _turned(quat: np.ndarray, rotvec) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    return (Rotation.from_quat(quat) * Rotation.from_rotvec(rotvec)).as_quat()


@pytest.mark.parametrize("seed", [36, 282])
def test_frame_whose_z_lies_in_the_surface_does_not_overrule_the_positions(seed):
    """A recording of a flange frame whose z lies along the surface (x along the tool):
    the axes disagree with every plane the positions support, so the positions decide
    (a squeegee's two strokes, an in-place scrub: right from positions alone)."""
    from extraction.simulator import random_style_case

    case = random_style_case(seed)
    d = case.demonstration
    flange = _turned(d.orientation, [0.0, math.pi / 2, 0.0])
    est = estimate_surface(d.t, d.position, P, flange)
    assert _angle_to(est, case.surface) < 3.0
    assert not est.axes_used and est.axis_agreement is not None


def test_axis_weight_zero_ignores_the_orientations():
    from extraction.simulator import random_style_case

    case = random_style_case(168)
    d = case.demonstration
    off = dataclasses.replace(P, estimate_axis_weight=0.0)
    a = estimate_surface(d.t, d.position, off, d.orientation)
    b = estimate_surface(d.t, d.position, off)
    assert a.to_dict() == b.to_dict() and a.axis_agreement is None


def test_line_of_contact_on_a_slope_turns_toward_the_tool_axis():
    """One straight back-and-forth stroke across a 30 degree slope: the plane around the
    line is open; the tool's axis (the slope's normal) closes it, world z otherwise."""
    from extraction.estimate import _spread_prior

    rng = np.random.default_rng(3)
    line = np.array([1.0, 0.0, 0.0])
    normal = np.array([0.0, -math.sin(math.pi / 6), math.cos(math.pi / 6)])
    q = np.outer(rng.uniform(0.0, 0.3, 400), line) + rng.normal(0.0, 2e-4, (400, 3))
    w = np.full(400, 1e-3)
    axes = normal + rng.normal(0.0, 0.02, (400, 3))
    axes /= np.linalg.norm(axes, axis=1)[:, None]
    start = np.array([0.0, 0.3, 0.95]) / np.linalg.norm([0.0, 0.3, 0.95])
    assert np.allclose(_spread_prior(q, w, start, axes), normal, atol=0.01)
    assert np.allclose(_spread_prior(q, w, start), [0.0, 0.0, 1.0], atol=1e-3)
    # an axis along the line says nothing about the plane around it: world z
    along = np.tile(line, (400, 1))
    assert np.allclose(_spread_prior(q, w, start, along), [0.0, 0.0, 1.0], atol=1e-3)


def test_round_spot_takes_the_tool_axis():
    """A 1.3 cm scrubbed spot (style seed 276): its samples set no plane (the spread off
    any plane is like the spread in it), so the tool's axis is the normal; the refit
    alone turned it 87 degrees."""
    from extraction.simulator import random_style_case

    case = random_style_case(276)
    d = case.demonstration
    est = estimate_surface(d.t, d.position, P, d.orientation)
    assert _angle_to(est, case.surface) < 2.0
    assert _angle_to(estimate_surface(d.t, d.position, P), case.surface) < 2.0  # world z


def test_spread_prior_keeps_the_normal_out_of_the_surface():
    """The prior's axis may point either way; the normal is re-oriented toward the
    samples off the surface (the lifts)."""
    from extraction.simulator import random_style_case

    case = random_style_case(168)
    d = case.demonstration
    flipped = d.orientation.copy()
    flipped[::2] = _turned(flipped[::2], [math.pi, 0.0, 0.0])  # every other axis reversed
    est = estimate_surface(d.t, d.position, P, flipped)
    assert float(est.normal @ np.asarray(case.surface.normal)) > 0.99


@pytest.mark.parametrize("value", [-0.1, 1.5])
def test_axis_weight_is_a_share(value):
    from extraction.errors import InvalidInput

    with pytest.raises(InvalidInput, match="estimate_axis_weight"):
        dataclasses.replace(P, estimate_axis_weight=value)


@pytest.mark.parametrize("seed", range(4))
def test_low_lifts_do_not_lift_the_plane(seed):
    """1 cm lifts: the returns in the air lie inside the 1 cm band of the first estimate
    and lift its plane (by 4.4 mm: 9 strokes 2 cm apart were found); the estimate is made
    again with the band the lifts narrow it to."""
    demo = synth_demo(strokes=5, spacing=0.04, lift=0.01, seed=seed, noise=0.001)
    result = extract_pattern(demo, None, ExtractionParams())
    assert result.surface.origin[2] == pytest.approx(SURFACE.origin[2], abs=1e-3)
    assert result.estimate.contact_band < ExtractionParams().contact_height
    assert result.pattern.repetitions == 5
    assert result.pattern.repetition_spacing == pytest.approx(0.04, abs=2e-3)
