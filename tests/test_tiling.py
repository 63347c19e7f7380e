"""Tests of planner.tiling: the path's bounds, counts, lifts, directions and coverage."""

from __future__ import annotations

import itertools
import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from extraction import CleaningPattern, Surface
from planner.coverage import path_coverage
from planner.errors import Infeasible, InvalidConfig
from planner.path import path_to_csv
from planner.tiling import TilingParams, synthesize, tiling_plan
from planner.tools import get_tool

TRAIN = Surface(size=(0.45, 0.30), origin=(0.4, -0.5, 0.72))
TOL = 1e-9  # [m] round-off of the world <-> surface transforms


def straight(length=0.1):
    return np.column_stack([np.linspace(0, length, 5), np.zeros(5), np.zeros(5)])


def zigzag(length=0.05, amp=0.04, cycles=1):
    a = np.linspace(0.0, length, 2 * cycles + 1)
    r = np.where(np.arange(a.size) % 2 == 1, amp, 0.0)
    return np.column_stack([a, r, np.zeros_like(a)])


def trochoid(length=0.05, radius=0.02, n=40):
    t = np.linspace(0.0, 1.0, n)
    a = length * t - radius * np.sin(2 * np.pi * t)
    r = radius * (1 - np.cos(2 * np.pi * t))
    return np.column_stack([a, r, 0.001 * np.sin(7 * t)])  # z: hand noise, dropped


def pattern(
    points,
    tool_class,
    app_axis="y",
    app_sign=1,
    rep_sign=1,
    reps=3,
    spacing=0.1,
    train=TRAIN,
    **par,
):
    return CleaningPattern(
        tool_class=tool_class,
        application_axis=app_axis,
        application_sign=app_sign,
        repetition_axis="x" if app_axis == "y" else "y",
        repetition_sign=rep_sign,
        repetitions=reps,
        repetition_spacing=spacing,
        points=points,
        training_surface=train,
        parameters=par,
    )


def local(path, target=None):
    return (target or path.surface).to_surface(path.position)


def frame(path):
    return Rotation.from_quat(path.orientation).as_matrix()


def check_structure(path, params=None):
    """Lift, contacts, lift per stroke; lifts straight above the stroke's ends; all inside."""
    params = params or TilingParams()
    target = path.surface
    p = local(path)
    c, s = path.contact, path.stroke
    assert np.array_equal(~c, s == -1)
    assert path.n_strokes >= 1 and np.count_nonzero(~c) == 2 * path.n_strokes
    for k, sl in enumerate(path.stroke_slices()):
        assert np.all(s[sl] == k) and np.all(c[sl])
        before, after = sl.start - 1, sl.stop
        assert not c[before] and not c[after]
        assert p[before] == pytest.approx([*p[sl.start, :2], params.lift_height], abs=TOL)
        assert p[after] == pytest.approx([*p[sl.stop - 1, :2], params.lift_height], abs=TOL)
        steps = np.linalg.norm(np.diff(p[sl], axis=0), axis=1)
        assert steps.max() <= params.resample_step + TOL
    assert len(path) == np.count_nonzero(c) + 2 * path.n_strokes  # nothing else
    assert np.all(target.contains(p[c], tol=TOL)) and np.all(np.abs(p[c, 2]) <= TOL)
    q = path.orientation
    assert np.allclose(np.linalg.norm(q, axis=1), 1.0) and np.all(q[:, 3] >= 0)
    assert np.allclose(frame(path)[:, :, 2], target.rotation[:, 2])


def test_structure_orientation_and_corner():
    target = Surface(size=(0.6, 0.5), origin=(0.3, -0.2, 0.7), yaw=0.5)
    pat = pattern(zigzag(), "omnidirectional", app_axis="x", app_sign=-1, rep_sign=-1, reps=4)
    path = synthesize(pat, target, tool_width=0.09, tool_depth=0.06)
    check_structure(path)
    assert path.surface is target and path.tool_class == "omnidirectional"
    # x of the contact frame: the application direction -x of the target
    assert np.allclose(frame(path)[:, :, 0], -target.rotation[:, 0])
    p = local(path)
    first = path.stroke_slices()[0]
    # starting corner (L, W): stroke 0 starts at high x and lies at high y, then strokes move down
    assert p[first.start, 0] == pytest.approx(0.6 - TilingParams().edge_margin)
    centres = [p[sl, 1].mean() for sl in path.stroke_slices()]
    assert centres[0] > 0.5 - 0.1 and np.all(np.diff(centres) < 0)
    assert np.all(np.diff(p[first, 0]) <= TOL)  # progresses towards -x
    summary = tiling_plan(pat, target, tool_width=0.09, tool_depth=0.06)
    assert summary.start_corner == (0.6, 0.5)
    assert summary.strokes == path.n_strokes


def test_repeats_fill_the_application_length():
    target = Surface(size=(0.3, 0.62), origin=(0, 0, 0))
    pat = pattern(zigzag(0.05, 0.03), "omnidirectional", app_axis="y")
    s = tiling_plan(pat, target, tool_width=0.09)
    usable = 0.62 - 2 * TilingParams().edge_margin
    assert s.repeats_per_stroke == 12
    assert s.repeats_per_stroke * 0.05 * s.scale_application == pytest.approx(usable)
    path = synthesize(pat, target, tool_width=0.09)
    p = local(path)[path.contact]
    assert p[:, 1].min() == pytest.approx(0.002) and p[:, 1].max() == pytest.approx(0.618)


def test_ratio_rule_and_gap_filling():
    target = Surface(size=(0.9, 0.6), origin=(0, 0, 0))
    pat = pattern(straight(), "unidirectional", app_axis="x", reps=3)  # 3 strokes on 0.30 m
    s = tiling_plan(pat, target, tool_width=0.12)
    assert s.strokes_ratio == 6 and s.strokes == 6
    # the same six strokes leave gaps for a 0.1 m tool: one more
    assert tiling_plan(pat, target, tool_width=0.1).strokes == 7
    # one demonstrated stroke: the ratio rule gives 2, which would leave a gap for a 0.1 m tool
    lone = pattern(straight(), "unidirectional", app_axis="x", reps=1)
    s = tiling_plan(lone, target, tool_width=0.1)
    assert s.strokes_ratio == 2 and s.strokes > 2
    assert s.spacing <= s.band_width - TilingParams().stroke_overlap + TOL
    assert synthesize(lone, target, tool_width=0.1).n_strokes == s.strokes
    no_fill = TilingParams(fill_gaps=False)
    assert synthesize(lone, target, no_fill, tool_width=0.1).n_strokes == 2
    # without a tool width the demonstration's spacing is the covered band
    s = tiling_plan(lone, target, tool_width=None)
    assert s.band_width == pytest.approx(lone.repetition_spacing)
    assert s.spacing <= 0.1 - TilingParams().stroke_overlap + TOL


def test_first_and_last_footprints_reach_the_edges():
    target = Surface(size=(0.5, 0.37), origin=(0, 0, 0))
    path = synthesize(pattern(straight(), "unidirectional", app_axis="x"), target, tool_width=0.08)
    ys = sorted({round(float(v), 9) for v in local(path)[path.contact, 1]})
    assert ys[0] == pytest.approx(0.04, abs=0.001) and ys[-1] == pytest.approx(0.33, abs=0.001)


def test_measured_band_is_narrower_for_a_sparse_zigzag():
    sponge = get_tool("sponge")
    sparse = pattern(zigzag(0.2, 0.05), "omnidirectional", app_axis="x", reps=1)
    target = TRAIN
    measured = tiling_plan(sparse, target, tool_width=sponge.width, tool_depth=sponge.depth)
    simple = tiling_plan(
        sparse, target, TilingParams(measure_band=False, smoothing=0.0), tool_width=sponge.width
    )
    assert simple.band_width == pytest.approx(0.05 + sponge.width)
    assert measured.band_width < simple.band_width - 0.01
    assert measured.strokes > simple.strokes
    cov = {}
    for name, params in (
        ("measured", TilingParams()),
        ("simple", TilingParams(measure_band=False)),
    ):
        path = synthesize(sparse, target, params, tool_width=sponge.width, tool_depth=sponge.depth)
        cov[name] = path_coverage(path, sponge).fraction
    assert cov["measured"] >= 0.97 and cov["measured"] > cov["simple"]


def test_alternating_only_for_omnidirectional_tools():
    target = Surface(size=(0.4, 0.4), origin=(0, 0, 0))
    omni = pattern(zigzag(), "omnidirectional", app_axis="x", alternating=True)
    path = synthesize(omni, target, tool_width=0.09)
    p = local(path)
    slices = path.stroke_slices()
    assert p[slices[0].start, 0] < 0.01 and p[slices[1].start, 0] > 0.39
    assert p[slices[2].start, 0] < 0.01
    assert np.allclose(frame(path)[:, :, 0], target.rotation[:, 0])  # one orientation throughout
    uni = pattern(straight(), "unidirectional", app_axis="x", alternating=True)
    path = synthesize(uni, target, tool_width=0.09)
    starts = [local(path)[sl.start, 0] for sl in path.stroke_slices()]
    assert np.allclose(starts, TilingParams().edge_margin)


def test_unidirectional_contact_motion_is_monotone():
    wobbly = np.array([[0, 0, 0], [0.03, 0.0, 0], [0.02, 0.005, 0], [0.06, 0.0, 0], [0.08, 0.0, 0]])
    target = Surface(size=(0.5, 0.3), origin=(0.1, 0.2, 0.7), yaw=-2.0)
    path = synthesize(
        pattern(wobbly, "unidirectional", app_axis="x", app_sign=-1), target, tool_width=0.1
    )
    check_structure(path)
    x_axis = frame(path)[0, :, 0]
    for sl in path.stroke_slices():
        assert np.all(np.diff(path.position[sl], axis=0) @ x_axis >= -TOL)


def test_small_targets():
    pat = pattern(trochoid(0.05, 0.02), "omnidirectional", app_axis="y")
    extent = float(np.ptp(pat.points[:, 0]))
    # one pattern length along the application axis works (the pattern is squeezed)
    one = Surface(size=(0.2, 0.05), origin=(0, 0, 0))
    path = synthesize(pat, one, tool_width=0.09)
    check_structure(path)
    assert tiling_plan(pat, one, tool_width=0.09).repeats_per_stroke == 1
    # below min_scale of one pattern: Infeasible, naming the length needed
    tiny = Surface(size=(0.2, 0.45 * extent), origin=(0, 0, 0))
    with pytest.raises(Infeasible, match="application axis"):
        synthesize(pat, tiny, tool_width=0.09)
    # a pattern wider than the target is scaled across; much wider is infeasible
    narrow = Surface(size=(0.035, 0.3), origin=(0, 0, 0))
    s = tiling_plan(pat, narrow, tool_width=0.09)
    assert s.scale_repetition < 1 and s.strokes == 1
    check_structure(synthesize(pat, narrow, tool_width=0.09))
    with pytest.raises(Infeasible, match="repetition axis"):
        synthesize(pat, Surface(size=(0.015, 0.3), origin=(0, 0, 0)), tool_width=0.09)


def test_repeats_stay_within_min_scale():
    """Of the counts around a fit, one squeezing the pattern under min_scale is not chosen."""
    pat = pattern(straight(0.1), "unidirectional")
    m = TilingParams().edge_margin
    target = Surface(size=(0.3, 2 * m + 0.179), origin=(0, 0, 0))  # application axis y
    # the least squeeze or stretch: 2 repeats at 0.895
    assert tiling_plan(pat, target, tool_width=0.09).repeats_per_stroke == 2
    # under min_scale 0.9, 2 repeats would squeeze too much: 1 at 1.79
    strict = tiling_plan(pat, target, TilingParams(min_scale=0.9), tool_width=0.09)
    assert strict.repeats_per_stroke == 1
    assert strict.scale_application == pytest.approx(1.79)


def test_bad_arguments():
    pat = pattern(straight(), "unidirectional")
    with pytest.raises(InvalidConfig):
        synthesize(pat, TRAIN, tool_width=-0.1)
    with pytest.raises(InvalidConfig) as err:
        TilingParams(lift_height=0.0)
    assert err.value.field == "tiling.lift_height"
    with pytest.raises(InvalidConfig):
        TilingParams(min_scale=2.0)


def test_deterministic_bytes():
    pat = pattern(trochoid(), "omnidirectional", app_axis="x", rep_sign=-1)
    target = Surface(size=(0.55, 0.4), origin=(0.2, -0.3, 0.7), yaw=1.0)
    a = path_to_csv(synthesize(pat, target, tool_width=0.1, tool_depth=0.06))
    b = path_to_csv(synthesize(pat, target, tool_width=0.1, tool_depth=0.06))
    assert a == b


# ------------------------------------------------------------------- coverage of tilings
CASES = {
    "straight-sweeper": (straight(0.1), "unidirectional", "sweeper", "y", 1, 1, False),
    "straight-lint-roller": (straight(0.08), "unidirectional", "lint_roller", "x", -1, 1, False),
    "zigzag-sponge": (zigzag(0.05, 0.04), "omnidirectional", "sponge", "x", 1, -1, False),
    "trochoid-scrubber": (trochoid(0.05, 0.02), "omnidirectional", "scrubber", "y", -1, 1, True),
}
FACTORS = (0.5, 1.0, 2.0)


@pytest.mark.parametrize("case", list(CASES))
def test_coverage_on_targets_half_to_twice_the_training_size(case):
    points, cls, tool_name, axis, a_sign, r_sign, alternating = CASES[case]
    tool = get_tool(tool_name)
    pat = pattern(
        points,
        cls,
        app_axis=axis,
        app_sign=a_sign,
        rep_sign=r_sign,
        reps=3,
        alternating=alternating,
    )
    worst = 1.0
    for fx, fy in itertools.product(FACTORS, FACTORS):
        target = Surface(size=(0.45 * fx, 0.30 * fy), origin=(0.3, -0.4, 0.7), yaw=0.3)
        path = synthesize(pat, target, tool_width=tool.width, tool_depth=tool.depth)
        check_structure(path)
        worst = min(worst, path_coverage(path, tool).fraction)
    assert worst >= 0.97, f"{case}: worst coverage {worst:.4f}"


# ------------------------------------------------------------------- property tests
@st.composite
def problems(draw):
    kind = draw(st.sampled_from(["straight", "zigzag", "trochoid", "wobbly"]))
    length = draw(st.floats(0.02, 0.08))
    amp = draw(st.floats(0.0, 0.04))
    if kind == "straight":
        pts = straight(length)
    elif kind == "zigzag":
        pts = zigzag(length, amp * draw(st.sampled_from([1, -1])), draw(st.integers(1, 3)))
    elif kind == "trochoid":
        pts = trochoid(length, max(amp, 0.002))
    else:
        pts = np.array(
            [[0, 0, 0], [0.6 * length, 0.3 * amp, 0], [0.4 * length, amp, 0], [length, 0, 0]]
        )
    train = Surface(size=(draw(st.floats(0.2, 0.8)), draw(st.floats(0.2, 0.8))), origin=(0, 0, 0))
    pat = pattern(
        pts,
        draw(st.sampled_from(["unidirectional", "omnidirectional"])),
        app_axis=draw(st.sampled_from(["x", "y"])),
        app_sign=draw(st.sampled_from([1, -1])),
        rep_sign=draw(st.sampled_from([1, -1])),
        reps=draw(st.integers(1, 6)),
        spacing=draw(st.floats(0.02, 0.2)),
        train=train,
        alternating=draw(st.booleans()),
    )
    tilt = draw(st.floats(0.0, 0.3))
    target = Surface(
        size=(draw(st.floats(0.1, 1.5)), draw(st.floats(0.1, 1.5))),
        origin=(draw(st.floats(-1, 1)), draw(st.floats(-1, 1)), draw(st.floats(0, 1))),
        yaw=draw(st.floats(-math.pi, math.pi)),
        normal=(math.sin(tilt), 0.0, math.cos(tilt)),
    )
    width = draw(st.one_of(st.none(), st.floats(0.03, 0.25)))
    depth = draw(st.one_of(st.none(), st.floats(0.0, 0.06)))
    params = TilingParams(
        lift_height=draw(st.floats(0.01, 0.1)), edge_margin=draw(st.floats(0.0, 0.005))
    )
    return pat, target, width, depth, params


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(problems())
def test_tiling_properties(problem):
    pat, target, width, depth, params = problem
    path = synthesize(pat, target, params, tool_width=width, tool_depth=depth)
    check_structure(path, params)  # bounds, lifts at lift_height, structure, orientation
    p = local(path)
    assert np.all(p[path.contact, :2] >= params.edge_margin - TOL)
    assert np.all(p[path.contact, :2] <= np.asarray(target.size) - params.edge_margin + TOL)
    ir = 0 if pat.repetition_axis == "x" else 1
    ratio = max(1, round(pat.repetitions * target.size[ir] / pat.training_surface.size[ir]))
    assert path.n_strokes >= ratio
    x_axis = frame(path)[0, :, 0]
    if pat.tool_class == "unidirectional":
        for sl in path.stroke_slices():
            assert np.all(np.diff(path.position[sl], axis=0) @ x_axis >= -TOL)


def test_smoothing_removes_sensor_noise_but_keeps_the_pattern():
    """Regression: tremor and sensor noise in a demonstrated straight pattern became
    curvature of ~60 1/m in the path, which capped the arm at ~0.1 m/s on the sweeper."""
    rng = np.random.default_rng(3)
    a = np.linspace(0.0, 0.2, 400)
    noisy = np.column_stack([a + rng.normal(0, 5e-4, a.size), rng.normal(0, 5e-4, a.size), 0 * a])
    noisy[:, 0] = np.maximum.accumulate(noisy[:, 0])
    pat = pattern(noisy, "unidirectional", app_axis="y", reps=3)
    target = Surface(size=(0.3, 0.4), origin=(0.38, -0.5, 0.65))

    def curvature(path):
        sl = path.stroke_slices()[0]
        p = path.position[sl]
        d = np.diff(p, axis=0)
        ds = np.linalg.norm(d, axis=1)
        t = d / ds[:, None]
        return np.median(np.linalg.norm(np.diff(t, axis=0), axis=1) / ds[1:])

    keep = TilingParams(straighten_unidirectional=False)
    rough = curvature(synthesize(pat, target, replace(keep, smoothing=0.0), tool_width=0.2))
    smooth = curvature(synthesize(pat, target, keep, tool_width=0.2))
    straight = curvature(synthesize(pat, target, TilingParams(), tool_width=0.2))
    assert rough > 20.0
    assert smooth < rough / 5
    assert straight < 1e-6


def test_max_waypoints_is_bounded_at_its_documented_edges():
    from planner.tiling import MAX_WAYPOINTS_LIMIT

    for ok in (1, MAX_WAYPOINTS_LIMIT):
        assert TilingParams(max_waypoints=ok).max_waypoints == ok
    for bad in (0, MAX_WAYPOINTS_LIMIT + 1, 10**12, 1.5, True):
        with pytest.raises(InvalidConfig, match=r"tiling.max_waypoints.*in \[1, 1000000\]"):
            TilingParams(max_waypoints=bad)
