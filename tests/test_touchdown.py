"""Touch-down and lift-off from positions alone (extraction.touchdown)."""

import numpy as np
import pytest

from extraction.errors import InvalidInput
from extraction.params import ExtractionParams
from extraction.simulator import DEFAULT_SIM_PARAMS, simulate
from extraction.simulator.timeline import minjerk
from extraction.touchdown import refine_contact_ends

RATE = 100.0
PARAMS = ExtractionParams()


def _pressed_stroke(seed: int, speed: float, noise: float, soft: bool = False):
    """Heights [m] of a descent from 5 cm, 3 s of contact and a rise, at 100 Hz, and the
    true contact mask. The descent reaches the part at ``speed`` [m/s] (or at rest:
    ``soft``); the rise leaves it at ``speed``; contact wobbles by 1 mm at 1 Hz."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, 6.0, 1.0 / RATE)
    t_on, t_off = 1.503, 4.497  # between samples
    z = np.zeros_like(t)
    air_in, air_out = t < t_on, t >= t_off
    if soft:
        z[air_in] = 0.05 * (1.0 - minjerk(t[air_in] / t_on))
    else:  # a parabola that ends at the part at -speed, from 5 cm
        dt = t_on - t[air_in]
        z[air_in] = np.minimum(0.05, speed * dt + 0.2 * dt**2)
    z[air_out] = np.minimum(0.05, speed * (t[air_out] - t_off) + 0.2 * (t[air_out] - t_off) ** 2)
    inside = ~air_in & ~air_out
    z[inside] = 0.001 * np.sin(2 * np.pi * (t[inside] - t_on))
    z += rng.normal(0.0, noise, t.size)
    return t, z, inside


def _ends(mask):
    idx = np.flatnonzero(mask)
    return int(idx[0]), int(idx[-1])


@pytest.mark.parametrize("seed", range(5))
def test_a_pressed_touch_down_and_lift_off_are_found_to_a_sample(seed):
    t, z, truth = _pressed_stroke(seed, speed=0.05, noise=0.0002)
    band = np.abs(z) <= PARAMS.contact_height
    assert _ends(band)[0] < _ends(truth)[0] - 10  # the band alone is far early
    refined, edges = refine_contact_ends(t, z, band, PARAMS)
    assert [e.kind for e in edges] == ["touch_down", "lift_off"]
    (a, b), (ta, tb) = _ends(refined), _ends(truth)
    assert abs(a - ta) <= 1 and abs(b - tb) <= 1
    assert not np.any(refined & ~band)  # contact only shrinks
    assert all(e.speed_change > 0.03 for e in edges)


def test_a_soft_landing_is_not_cut_short():
    """A tool set down at rest shows no real kink: whatever the fit finds lies between
    the band's edge and the touch-down, so no true contact is lost."""
    for seed in range(3):
        t, z, truth = _pressed_stroke(seed, speed=0.05, noise=0.0002, soft=True)
        band = np.abs(z) <= PARAMS.contact_height
        refined, _ = refine_contact_ends(t, z, band, PARAMS)
        assert _ends(band)[0] <= _ends(refined)[0] <= _ends(truth)[0]


def test_a_flickering_band_edge_is_one_contact():
    """A noisy sample at the band's edge splits no contact: the kink is still found."""
    t, z, truth = _pressed_stroke(1, speed=0.05, noise=0.0002)
    band = np.abs(z) <= PARAMS.contact_height
    first = _ends(band)[0]
    band[first + 1] = False  # one sample out of the band just after its edge
    refined, edges = refine_contact_ends(t, z, band, PARAMS)
    assert abs(_ends(refined)[0] - _ends(truth)[0]) <= 1
    assert edges[0].band_index == first


def test_minimum_speed_is_the_gate():
    t, z, _ = _pressed_stroke(2, speed=0.05, noise=0.0002)
    band = np.abs(z) <= PARAMS.contact_height
    strict = ExtractionParams(contact_edge_min_speed=1.0)  # no kink is that sharp
    refined, edges = refine_contact_ends(t, z, band, strict)
    assert edges == () and np.array_equal(refined, band)


@pytest.mark.parametrize("field", ["contact_edge_search", "contact_edge_min_speed"])
def test_negative_edge_parameters_are_refused(field):
    with pytest.raises(InvalidInput, match=field):
        ExtractionParams(**{field: -0.1})


def test_the_simulated_tool_touches_down_moving():
    """The simulator's descent is cut where it meets the part (touchdown_depth > 0), so
    the tool arrives at cm/s; touchdown_depth 0 is the old soft landing at rest."""
    for depth, lo, hi in ((DEFAULT_SIM_PARAMS.touchdown_depth, 0.01, 0.2), (0.0, -0.003, 0.003)):
        params = DEFAULT_SIM_PARAMS.__class__(touchdown_depth=depth, sensor_noise=0.0)
        sd = simulate("sweeper", seed=3, params=params)
        z = sd.surface.to_surface(sd.clean_position)[:, 2]
        t = sd.demonstration.t
        on = np.flatnonzero(np.diff(sd.contact.astype(int)) == 1)  # last air sample
        speed = (z[on - 1] - z[on]) / (t[on] - t[on - 1])
        assert np.all((speed >= lo) & (speed <= hi)), (depth, speed)
