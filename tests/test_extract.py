"""Tests of extraction.extract (the orchestrator), with small synthetic demonstrations.

``synth_demo`` builds demonstrations of known truth; the other extraction tests
import it from here.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from extraction import Demonstration, DemonstrationRejected, InvalidInput, Surface
from extraction.extract import ExtractionParams, extract_pattern

SURFACE = Surface(size=(0.45, 0.30), origin=(0.40, -0.55, 0.72), yaw=0.2)


def synth_demo(
    *,
    style: str = "straight",
    axis: str = "y",
    sign: int = 1,
    rep_sign: int = 1,
    strokes: int = 4,
    boustrophedon: bool = False,
    angle: float = 0.0,
    rate: float = 100.0,
    irregular: bool = False,
    lift: float = 0.05,
    noise: float = 0.0005,
    speed: float = 0.15,
    loop: float = 0.03,
    seed: int = 0,
    surface: Surface = SURFACE,
    length: float = 0.30,
    spacing: float = 0.06,
    order: tuple[int, ...] | None = None,
) -> Demonstration:
    """A demonstration on ``surface`` with known axes, style and stroke count.

    Strokes of ``length`` [m] at ``speed`` [m/s], ``spacing`` [m] apart, in the
    surface frame rotated by ``angle`` [rad]; spiral loops / zigzag of radius
    or amplitude ``loop`` [m]; lifts of height ``lift`` [m] between strokes. ``order``:
    the strips in the order they are wiped (default: side by side, in turn).
    """
    rng = np.random.default_rng(seed)
    keys_t: list[np.ndarray] = []
    keys_p: list[np.ndarray] = []
    now = 0.0
    centre = np.array([0.5 * surface.size[0], 0.5 * surface.size[1]])
    c, s = math.cos(angle), math.sin(angle)
    rot = np.array([[c, -s], [s, c]])
    u_app = np.array([1.0, 0.0]) if axis == "x" else np.array([0.0, 1.0])
    u_rep = np.array([0.0, 1.0]) if axis == "x" else np.array([1.0, 0.0])

    def add(tt: np.ndarray, pts: np.ndarray) -> None:
        nonlocal now
        keys_t.append(now + tt)
        keys_p.append(pts)
        now = float(keys_t[-1][-1])

    offsets = (np.arange(strokes) - 0.5 * (strokes - 1)) * spacing * rep_sign
    if order is not None:
        offsets = offsets[list(order)]
    prev = None
    for k, off in enumerate(offsets):
        direction = sign * (-1 if boustrophedon and k % 2 else 1)
        dur = length / speed
        tt = np.linspace(0.0, dur, int(dur * 200) + 1)
        a = direction * (-0.5 * length + speed * tt)
        if style == "spiral":
            w = 2 * math.pi / 1.0
            a = a + direction * loop * (np.cos(w * tt) - 1) * 0.8
            r = loop * np.sin(w * tt)
        elif style == "zigzag":
            r = loop * (2 / math.pi) * np.arcsin(np.sin(2 * math.pi * tt / 1.0))
        else:
            r = np.zeros_like(tt)
        xy = centre + ((a[:, None] * u_app + (off + r)[:, None] * u_rep) @ rot.T)
        start3 = np.array([*xy[0], lift])
        if prev is None:
            add(np.array([0.0]), start3[None])
        else:
            add(np.array([1.0]), start3[None])  # transfer in the air
        add(np.array([0.6]), np.array([[*xy[0], 0.0]]))  # entry
        add(tt[1:] + 0.01, np.column_stack([xy[1:], np.zeros(len(xy) - 1)]))
        add(np.array([0.6]), np.array([[*xy[-1], lift]]))  # exit
        prev = xy[-1]
    kt, kp = np.concatenate(keys_t), np.concatenate(keys_p)
    n = int(now * rate)
    if irregular:
        t = np.sort(rng.uniform(0.0, now, n))
        t = np.unique(np.round(t, 6))
    else:
        t = np.arange(n) / rate
    p = np.column_stack([np.interp(t, kt, kp[:, i]) for i in range(3)])
    p += rng.normal(0.0, noise, p.shape)
    world = surface.to_world(p)
    q = np.tile([0.0, 0.0, 0.0, 1.0], (len(t), 1))
    return Demonstration(t=t, position=world, orientation=q)


def test_straight_demo_gives_unidirectional_pattern():
    res = extract_pattern(synth_demo(axis="y", sign=-1, rep_sign=1, strokes=5), SURFACE)
    pat = res.pattern
    assert pat.tool_class == "unidirectional"
    assert (pat.application_axis, pat.application_sign) == ("y", -1)
    assert (pat.repetition_axis, pat.repetition_sign) == ("x", 1)
    assert pat.repetitions == 5
    assert pat.repetition_spacing == pytest.approx(0.06, abs=0.003)
    # middle half of a 0.30 m stroke, minus the trimmed ends
    assert 0.10 < pat.application_length < 0.16
    assert pat.repetition_extent < 0.01


@pytest.mark.parametrize("style", ["spiral", "zigzag"])
def test_omni_styles(style):
    res = extract_pattern(synth_demo(style=style, axis="x", sign=1, rep_sign=-1), SURFACE)
    pat = res.pattern
    assert pat.tool_class == "omnidirectional"
    assert (pat.application_axis, pat.application_sign) == ("x", 1)
    assert pat.repetition_sign == -1
    # one full cycle (1 s at 0.15 m/s) whose ends meet in r
    assert pat.application_length == pytest.approx(0.15, abs=0.02)
    assert abs(pat.points[-1, 1]) < 0.005
    assert pat.repetition_extent == pytest.approx(0.06, abs=0.01)


def test_start_is_first_contact_sample():
    demo = synth_demo(axis="y", sign=1, rep_sign=1, noise=0.0)
    res = extract_pattern(demo, SURFACE)
    sx, sy = res.pattern.start
    # first stroke starts at y = W/2 - 0.15, x = L/2 - 1.5 * 0.06
    assert sx == pytest.approx(0.225 - 0.09, abs=1e-3)
    assert sy == pytest.approx(0.15 - 0.15, abs=0.01)


def test_diagnostics_and_parameters_are_json_and_deterministic():
    demo = synth_demo(style="spiral", seed=3)
    a = extract_pattern(demo, SURFACE).pattern.to_dict()
    b = extract_pattern(demo, SURFACE).pattern.to_dict()
    text = json.dumps(a, sort_keys=True)
    assert text == json.dumps(b, sort_keys=True)
    diag, par = a["diagnostics"], a["parameters"]
    for key in (
        "repetitions_found",
        "rejected_repetitions",
        "candidates_considered",
        "candidates_rejected",
        "chosen_candidate",
        "pca_stroke_angle",
        "alternating",
    ):
        assert key in diag
    assert par["lift_min_height"] == ExtractionParams().lift_min_height
    assert par["alternating"] is False
    assert diag["chosen_candidate"]["status"] == "chosen"


def test_estimated_surface_reported_in_diagnostics():
    res = extract_pattern(synth_demo(style="zigzag", seed=5))
    est = res.pattern.diagnostics["surface_estimate"]
    assert np.allclose(est["normal"], [0, 0, 1], atol=0.01)
    assert est["fit_rms"] < 0.002
    assert res.pattern.application_axis in ("x", "y")
    assert res.pattern.tool_class == "omnidirectional"


def test_invalid_input():
    demo = synth_demo()
    pos = demo.position.copy()
    pos[7, 1] = np.nan
    with pytest.raises(InvalidInput) as exc:
        extract_pattern(
            Demonstration(t=demo.t, position=pos, orientation=demo.orientation), SURFACE
        )
    assert exc.value.row == 9 and exc.value.field == "position"
    t = demo.t.copy()
    t[20] = t[19]
    with pytest.raises(InvalidInput) as exc:
        extract_pattern(
            Demonstration(t=t, position=demo.position, orientation=demo.orientation), SURFACE
        )
    assert exc.value.field == "t"
    short = Demonstration(
        t=demo.t[:5], position=demo.position[:5], orientation=demo.orientation[:5]
    )
    with pytest.raises(InvalidInput):
        extract_pattern(short, SURFACE)


def test_rejections_carry_reason_and_advice():
    with pytest.raises(DemonstrationRejected) as exc:
        extract_pattern(synth_demo(strokes=1), SURFACE)
    assert exc.value.reason == "too_few_strokes"
    high = Surface(size=SURFACE.size, origin=(0.40, -0.55, 0.60), yaw=0.2)
    with pytest.raises(DemonstrationRejected) as exc:
        extract_pattern(synth_demo(), high)
    assert exc.value.reason == "no_contact"
    # a given surface the motion never meets: the advice offers the estimate
    assert "leave the training surface out" in exc.value.advice
    assert str(exc.value) == f"{exc.value.message}: {exc.value.advice}"
    assert "lowest point" in exc.value.message


def test_no_contact_with_a_given_surface_is_learned_without_it():
    """Scrubbing in place on a curved part, the part's lowest plane given: the spot is
    centimetres above it, refused with the advice to estimate, which then learns it."""
    from extraction.simulator import simulate

    sd = simulate("sponge", seed=0, in_place=True, bend=0.06)
    with pytest.raises(DemonstrationRejected) as exc:
        extract_pattern(sd.demonstration, sd.surface)
    assert exc.value.reason == "no_contact"
    assert "leave the training surface out" in exc.value.advice
    res = extract_pattern(sd.demonstration)
    assert res.pattern.in_place


def test_60s_demo_is_deterministic():
    """A 60 s recording extracts, twice alike (its speed is a row of scripts/bench.py)."""
    demo = synth_demo(style="spiral", strokes=9, length=0.9, speed=0.15, seed=1)
    assert demo.duration > 60.0
    first = extract_pattern(demo, SURFACE).pattern.to_dict()
    assert extract_pattern(demo, SURFACE).pattern.to_dict() == first


def test_params_are_validated():
    with pytest.raises(InvalidInput) as exc:
        ExtractionParams(contact_height=-0.01)
    assert exc.value.field == "contact_height"
    with pytest.raises(InvalidInput):
        ExtractionParams(middle_fraction=0.0)
    with pytest.raises(InvalidInput):
        ExtractionParams(min_strokes=1)


def test_work_and_share_parameters_are_bounded_at_their_edges():
    """A million RANSAC draws took 22 GB, 1e9 re-fits never ended, a quantile of 1e9
    indexed past the samples: each is refused naming it, and its edges are accepted."""
    from extraction.params import EXTRACTION_RANGES

    for name, (lo, hi) in EXTRACTION_RANGES.items():
        for ok in (lo, hi):
            assert getattr(ExtractionParams(**{name: ok}), name) == ok
        above = hi + 1 if isinstance(hi, int) else hi * (1 + 1e-9)
        for bad in [above] if lo == 0 else [lo - 1, above]:
            with pytest.raises(InvalidInput) as exc:
                ExtractionParams(**{name: bad})
            assert exc.value.field == name and "must be in [" in str(exc.value)


def test_pca_drift_refinement_closes_spiral_cycles():
    # short spiral strokes (two loops): the principal axis alone is biased by the loops
    demo = synth_demo(style="spiral", axis="x", strokes=4, seed=8)
    with_refine = extract_pattern(demo, SURFACE).pattern
    without = extract_pattern(demo, SURFACE, ExtractionParams(max_drift_correction=0.0)).pattern
    assert abs(with_refine.points[-1, 1]) < 0.003
    assert abs(without.points[-1, 1]) > abs(with_refine.points[-1, 1])
