"""Training surfaces that are not level planes: slopes, walls, curved parts, one line.

Tests of extraction.estimate (RANSAC plane, any orientation) and
extraction.surface_shape (height above a fitted quadric) through extract_pattern.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from extraction import Surface
from extraction.errors import InvalidInput
from extraction.extract import ExtractionParams, extract_pattern
from extraction.simulator import simulate
from extraction.surface_shape import fit_height_map

WALL = Surface(size=(0.5, 0.4), origin=(0.6, -0.3, 0.6), yaw=math.pi / 2, normal=(-1.0, 0.0, 0.0))
SLOPE = Surface(size=(0.5, 0.4), origin=(0.4, -0.3, 0.7), yaw=0.1, normal=(0.0, -0.5, 1.0))


@pytest.mark.parametrize("surface", [WALL, SLOPE], ids=["wall", "slope"])
@pytest.mark.parametrize("tool", ["sponge", "sweeper"])
def test_any_orientation_without_a_surface(surface, tool):
    sd = simulate(tool, seed=2, surface=surface)
    res = extract_pattern(sd.demonstration)
    assert np.allclose(res.estimate.normal, surface.normal, atol=0.01)
    assert res.estimate.fit_rms < 0.002
    assert 0.3 < res.estimate.held_fraction <= 1.0
    assert res.pattern.repetitions == sd.truth["repetitions"]
    assert res.pattern.diagnostics["surface_estimate"]["held_fraction"] > 0.3


def test_scrubbing_along_a_line_keeps_the_normal_up():
    """Back and forth in place: every contact sample on a line, the plane is open."""
    sd = simulate("scrubber", seed=4, style="zigzag", in_place=True)
    res = extract_pattern(sd.demonstration)
    assert res.estimate.normal[2] > 0.99
    assert res.pattern.in_place


def test_curved_part_contact_above_the_fitted_shape():
    sd = simulate("sponge", seed=1, bend=0.10)
    res = extract_pattern(sd.demonstration, sd.surface)
    shape = res.pattern.diagnostics["surface_shape"]
    assert shape["curved"] and shape["used"]
    assert 0.03 < shape["deviation_from_plane"] <= 0.10 + 0.005
    assert shape["map_rms"] < 0.002
    assert res.pattern.repetitions == sd.truth["repetitions"]
    # contact ends: within a few samples of the truth at each stroke end
    seg = res.segmentation
    truth = np.flatnonzero(np.diff(np.r_[0, sd.contact.astype(int), 0]))
    starts, stops = truth[::2], truth[1::2]
    for a0, a1 in seg.applications:
        assert np.min(np.abs(starts - a0)) < 0.6 * sd.truth["rate"]  # the entry trim
        assert np.min(np.abs(stops - a1)) < 0.6 * sd.truth["rate"]


def test_flat_part_is_not_curved():
    sd = simulate("sponge", seed=1)
    shape = fit_height_map(
        sd.demonstration.t, sd.surface.to_surface(sd.demonstration.position), ExtractionParams()
    )
    assert not shape.curved
    assert shape.plane_rms < ExtractionParams().shape_flat_rms


@pytest.mark.parametrize("seed", [906, 1774])
def test_a_part_bent_2_cm_is_curved_without_its_lifts(seed):
    """Surface cases 906 (squeegee) and 1774 (lint roller): parts bent by 2-2.7 cm and
    wiped without lifting. The bend's crests look like lifts from the plane, so the fit
    without the lifts' upper parts keeps only the lower cells, where the plane leaves
    1.40-1.48 mm RMS (the quadric a third of it, 6-8 mm off the plane). Taken as flat
    under the old 1.5 mm bar, the crests left the contact band: the squeegee became an
    omnidirectional tool covering 0.70 of the demonstration, the lint roller lost a
    stroke."""
    from extraction.simulator import random_surface_case

    case = random_surface_case(seed)
    assert case.truth["kind"] == "curved"
    res = extract_pattern(case.demonstration, case.surface)
    shape = res.pattern.diagnostics["surface_shape"]
    assert shape["curved"] and shape["used"] and not shape["flat_without_lifts"]
    assert res.pattern.tool_class == case.truth["tool_class"]
    assert res.pattern.repetitions == case.truth["repetitions"]
    assert ExtractionParams().shape_flat_rms < 0.0014  # the lower cells' plane RMS


def test_slow_low_transfer_between_flat_strokes_is_not_a_curved_part():
    """Style case 44: 2 cm lifts risen at 3 cm/s (not steep) and a transfer between two
    flat strokes fitted a ridge (plane RMS 15 mm); without the lifts' upper parts the
    part is flat, and the two strokes are found (6 when taken above the ridge)."""
    from extraction.simulator import random_style_case

    sd = random_style_case(44)
    res = extract_pattern(sd.demonstration, sd.surface)
    shape = res.pattern.diagnostics["surface_shape"]
    assert not shape["curved"] and shape["flat_without_lifts"] and not shape["used"]
    assert res.pattern.repetitions == sd.truth["repetitions"] == 2


def test_curved_part_with_continuous_contact():
    """Surface case 2: a squeegee raster that never lifts over a 4.6 cm curved part. The
    descent and rise are one-sample steep runs at 100 Hz (their sign once came out 0, and
    no sample was contact-like); the plane 'found' 3 strokes of the 4."""
    from extraction.simulator import random_surface_case

    sd = random_surface_case(2)
    assert sd.truth["kind"] == "curved" and sd.truth["turns"] == "contact"
    res = extract_pattern(sd.demonstration, sd.surface)
    shape = res.pattern.diagnostics["surface_shape"]
    assert shape["curved"] and shape["used"]
    assert res.pattern.repetitions == sd.truth["repetitions"] == 4
    assert res.pattern.application_axis == sd.truth["application_axis"]


@pytest.mark.parametrize(
    "normal,yaw",
    [((0.0, 0.0, 1.0), 0.4), ((0.0, -0.5, 0.866025), 0.3), ((-1.0, 0.0, 0.0), 1.2)],
)
def test_yaw_gives_the_surface_x_axis_as_the_heading_projected_onto_the_plane(normal, yaw):
    """What docs/formats.md says of ``yaw`` on a tilted surface or a wall."""
    s = Surface(size=(0.3, 0.2), origin=(0.5, -0.2, 0.7), yaw=yaw, normal=normal)
    n = np.asarray(s.normal)
    heading = np.array([math.cos(yaw), math.sin(yaw), 0.0])
    x = heading - n * (heading @ n)
    np.testing.assert_allclose(s.rotation[:, 0], x / np.linalg.norm(x), atol=1e-12)
    np.testing.assert_allclose(s.rotation[:, 1], np.cross(n, s.rotation[:, 0]), atol=1e-12)


def test_a_normal_along_the_heading_suggests_yaws_across_it():
    with pytest.raises(InvalidInput, match="along the yaw heading") as exc:
        Surface(size=(0.3, 0.2), origin=(0.5, -0.2, 0.7), yaw=0.7853982, normal=(1, 1, 0))
    assert "yaw: 2.3562 or -0.7854" in str(exc.value) and exc.value.field == "normal"
    for yaw in (2.3562, -0.7854):
        s = Surface(size=(0.3, 0.2), origin=(0.5, -0.2, 0.7), yaw=yaw, normal=(1, 1, 0))
        assert abs(s.rotation[2, 0]) < 1e-12  # x horizontal, along the wall


def _tilted(surface: Surface, degrees: float) -> Surface:
    """``surface`` with its normal turned by ``degrees`` about the world x axis."""
    a = math.radians(degrees)
    n = np.asarray(surface.normal, dtype=float)
    rot = np.array(
        [[1.0, 0.0, 0.0], [0.0, math.cos(a), -math.sin(a)], [0.0, math.sin(a), math.cos(a)]]
    )
    return Surface(surface.size, surface.origin, surface.yaw, tuple(rot @ n))


def test_a_wrong_given_surface_is_named_in_the_advice():
    """A slope recorded against a level file: the rejection says the motion's own plane is
    20 degrees off and to leave --surface out (before: 'demonstrate again' only)."""
    from extraction import DemonstrationRejected

    sd = simulate("sweeper", seed=2, surface=SLOPE)
    level = Surface(SLOPE.size, SLOPE.origin, SLOPE.yaw)
    with pytest.raises(DemonstrationRejected) as info:
        extract_pattern(sd.demonstration, level)
    assert "the motion's own plane is 27 degrees from the given training surface" in str(info.value)
    assert "leave the training surface out (--surface)" in info.value.advice


@pytest.mark.parametrize(("degrees", "named"), [(4.0, False), (6.0, True)])
def test_own_plane_angle_at_its_edge(degrees, named):
    """OWN_PLANE_ANGLE (5 degrees): a given surface 4 degrees off the motion's plane is
    not named in the advice, one 6 degrees off is."""
    from extraction.extract import OWN_PLANE_ANGLE, _own_plane

    assert math.degrees(OWN_PLANE_ANGLE) == pytest.approx(5.0)
    sd = simulate("sponge", seed=1)
    other = _own_plane(sd.demonstration, _tilted(sd.surface, degrees), ExtractionParams())
    assert (other is not None) == named
    assert _own_plane(sd.demonstration, sd.surface, ExtractionParams()) is None


def test_a_flipped_normal_is_refused():
    """normal (0, 0, -1) for a level recording: the lifts lie below the surface and would
    be read as the contact (before: exit 0, a stroke short, the start off the surface)."""
    sd = simulate("sweeper", seed=2)
    s = sd.surface
    flipped = Surface(s.size, s.origin, s.yaw, (0.0, 0.0, -1.0))
    with pytest.raises(InvalidInput, match="field 'normal': the demonstration lies on the"):
        extract_pattern(sd.demonstration, flipped)


@pytest.mark.parametrize(
    ("low", "high", "refused"),
    [(-0.021, 0.01, True), (-0.019, 0.01, False), (-0.3, 0.0101, False), (-0.3, -0.001, True)],
)
def test_inward_side_at_its_edges(low, high, refused):
    """Refused when the motion leaves the contact band (0.01 m) only below the surface, by
    more than twice the band: the edges of both conditions."""
    from extraction.extract import _require_outward

    z = np.array([0.0, low, high, 0.001])
    if refused:
        with pytest.raises(InvalidInput, match="inward side"):
            _require_outward(z, ExtractionParams())
    else:
        _require_outward(z, ExtractionParams())
