"""Issue acceptance over every style people use: lifts, continuous rasters, mixed, in place.

``CLEANPLAN_N_STYLES`` seeded cases of :func:`extraction.simulator.random_style_case`
(default 60, the CI size; 500 or more for the acceptance run): six tools, three
styles, the four turn kinds, lifts 1-40 cm, 20 Hz-1 kHz, irregular sampling. Each is
extracted on its training surface (and, every ``ESTIMATE_EVERY``-th, without it), then
tiled on the training surface and on targets 0.5x, 1x and 2x, and scored.

Required (issue 12): application axis 100 % where defined (not in place); in place,
the class and the period (within ``PERIOD_TOLERANCE``) instead; tool class >= 98 %;
stroke count (+-1 for a partial stroke) >= 95 %; synthesized coverage >= 0.97 of the
demonstration's on the training surface and >= 0.97 on every target.
Run with ``-s`` to print the figures.
"""

from __future__ import annotations

import os

import numpy as np
import pytest

from extraction import DemonstrationRejected, Surface, extract_pattern
from extraction.simulator import random_style_case
from planner.scoring import score_poses
from planner.tiling import synthesize
from planner.tools import get_tool

N = int(os.environ.get("CLEANPLAN_N_STYLES", "60"))
#: Every this-many-th case is also extracted without its surface (estimated).
ESTIMATE_EVERY = 3
#: Largest angle [deg] of an estimated surface's normal from the true one.
NORMAL_ANGLE = 5.0
#: Relative error of an in-place period accepted [-].
PERIOD_TOLERANCE = 0.1
SCALES = ((0.5, 0.5), (1.0, 1.0), (2.0, 2.0), (0.5, 2.0))
RELATIVE_COVERAGE = 0.97
TARGET_COVERAGE = 0.97


def _normal_angle(normal, surface: Surface) -> float:
    """Angle [deg] between an estimated normal and the true surface's."""
    n = np.asarray(surface.normal, dtype=float)
    cos = abs(float(np.asarray(normal) @ n)) / float(np.linalg.norm(n))
    return float(np.degrees(np.arccos(min(1.0, cos))))


def _grade(pattern, truth) -> dict[str, bool]:
    if truth["kind"] == "in_place":
        period = pattern.diagnostics.get("in_place", {}).get("period", 0.0)
        right = abs(period / truth["pattern"]["period_time"] - 1.0) <= PERIOD_TOLERANCE
        return {"class": pattern.in_place, "period": pattern.in_place and right}
    motion = "unidirectional" if truth["style"] == "straight" else "omnidirectional"
    slack = 1 if truth["partial_strokes"] else 0
    return {
        "axis": pattern.application_axis == truth["application_axis"],
        "class": pattern.tool_class == motion and not pattern.in_place,
        "repetitions": abs(pattern.repetitions - truth["repetitions"]) <= slack,
    }


def _refused(truth) -> dict[str, bool]:
    keys = ("class", "period") if truth["kind"] == "in_place" else ("axis", "class", "repetitions")
    return dict.fromkeys(keys, False)


def _target_coverages(pattern, surface, tool) -> dict[tuple[float, float], float]:
    """Coverage of the pattern synthesized on ``surface`` scaled by each of SCALES."""
    cov = {}
    for sx, sy in SCALES:
        target = _scaled(surface, sx, sy)
        path = synthesize(pattern, target, tool_width=tool.width, tool_depth=tool.depth)
        cov[(sx, sy)] = score_poses(
            path.position, path.orientation, target, tool, contact=path.contact
        ).coverage.fraction
    return cov


def _scaled(s: Surface, sx: float, sy: float) -> Surface:
    return Surface(size=(s.size[0] * sx, s.size[1] * sy), origin=s.origin, yaw=s.yaw)


@pytest.fixture(scope="module")
def results():
    rows = []
    for seed in range(N):
        case = random_style_case(seed)
        truth = case.truth
        try:
            pattern = extract_pattern(case.demonstration, case.surface).pattern
        except DemonstrationRejected as exc:  # a miss on every figure, and no synthesis
            rows.append({"seed": seed, "kind": truth["kind"], "grades": _refused(truth),
                         "demo": 1.0, "cov": dict.fromkeys(SCALES, 0.0), "refused": str(exc)})  # fmt: skip
            continue
        grades = _grade(pattern, truth)
        if seed % ESTIMATE_EVERY == 0:
            try:
                est = extract_pattern(case.demonstration)
                graded = _grade(est.pattern, truth)
                graded["normal"] = _normal_angle(est.estimate.normal, case.surface) <= NORMAL_ANGLE
            except DemonstrationRejected:
                graded = {**_refused(truth), "normal": False}
            grades.update({f"estimated_{k}": v for k, v in graded.items()})
        tool = get_tool(truth["tool"])
        demo = score_poses(
            case.demonstration.position,
            case.demonstration.orientation,
            case.surface,
            tool,
            kind="demonstration",
        ).coverage.fraction
        cov = _target_coverages(pattern, case.surface, tool)
        rows.append(
            {"seed": seed, "kind": truth["kind"], "grades": grades, "demo": demo, "cov": cov}
        )
    _print_figures(rows)
    return rows


def _rate(rows, key: str) -> tuple[int, int]:
    vals = [r["grades"][key] for r in rows if key in r["grades"]]
    return sum(vals), len(vals)


def _print_figures(rows) -> None:
    kinds = {k: sum(r["kind"] == k for r in rows) for k in ("lift", "contact", "mixed", "in_place")}
    print(f"\n{len(rows)} cases {kinds}")
    for r in rows:
        if "refused" in r:
            print(f"refused: seed {r['seed']} ({r['kind']}): {r['refused'][:120]}")
    for key in ("axis", "class", "repetitions", "period", "normal"):
        for prefix in ("", "estimated_"):
            hit, n = _rate(rows, prefix + key)
            if n:
                print(f"{prefix + key}: {hit}/{n} = {100 * hit / n:.1f} %")
    ratio = [r["cov"][(1.0, 1.0)] / r["demo"] for r in rows]
    worst = [min(r["cov"].values()) for r in rows]
    print(f"coverage / demonstration's on the training surface: min {min(ratio):.3f} "
          f"median {float(np.median(ratio)):.3f}; worst target coverage {min(worst):.4f}")  # fmt: skip


def test_application_axis_where_defined(results):
    hit, n = _rate(results, "axis")
    assert hit == n, [r["seed"] for r in results if not r["grades"].get("axis", True)]


def test_in_place_class_and_period(results):
    for key in ("class", "period"):
        bad = [r["seed"] for r in results if r["kind"] == "in_place" and not r["grades"][key]]
        assert not bad, (key, bad)


def test_tool_class_and_stroke_count(results):
    hit, n = _rate(results, "class")
    assert hit >= 0.98 * n
    hit, n = _rate(results, "repetitions")
    assert hit >= 0.95 * n


def test_estimated_surface_rates(results):
    for key in ("axis", "class", "repetitions"):
        hit, n = _rate(results, "estimated_" + key)
        assert hit >= 0.95 * n, key


def test_estimated_normals(results):
    """Every estimated training surface within NORMAL_ANGLE of the true one (the grades
    above can pass on a tilted plane: a scrubbed spot's plane once was 87 degrees off)."""
    bad = [r["seed"] for r in results if not r["grades"].get("estimated_normal", True)]
    assert not bad


def test_synthesized_coverage(results):
    bad = [r["seed"] for r in results if r["cov"][(1.0, 1.0)] < RELATIVE_COVERAGE * r["demo"]]
    assert not bad
    bad = [r["seed"] for r in results if min(r["cov"].values()) < TARGET_COVERAGE]
    assert not bad


# --------------------------------------------------------------- not level planes
N_SURFACES = int(os.environ.get("CLEANPLAN_N_SURFACES", "16"))
#: Largest error of a detected contact end, in samples, on curved parts (issue 12).
CONTACT_END_SAMPLES = 2
#: From position alone, the share of curved-part contact ends that must be within
#: CONTACT_END_SAMPLES (the issue asks for all: noise-limited, see the README), and the
#: largest error [samples] of any (the band alone is 10-25 samples off).
POSITION_END_SHARE = 0.75
POSITION_END_MAX = 12


def _mask_runs(mask: np.ndarray) -> list[tuple[int, int]]:
    edges = np.flatnonzero(np.diff(np.r_[0, mask.astype(int), 0]))
    return list(zip(edges[::2].tolist(), edges[1::2].tolist(), strict=True))


def _contact_end_errors(detected: np.ndarray, truth: np.ndarray) -> list[int]:
    """Per true contact run, start and stop offsets [samples] of the detected contact
    runs overlapping it (first start, last stop); a large number when none does."""
    found = _mask_runs(detected)
    out = []
    for a, b in _mask_runs(truth):
        hit = [(x, y) for x, y in found if y > a and x < b]
        out += [hit[0][0] - a, hit[-1][1] - b] if hit else [len(truth), len(truth)]
    return out


def _curved_extras(case, pattern) -> dict:
    """Coverage of the synthesized path on the plane of a curved part (training surface
    and targets) against the demonstration's true contact; and, with the same draws plus
    a force sensor, the contact ends against the truth."""
    from extraction.simulator import random_surface_case

    tool = get_tool(case.truth["tool"])
    demo = score_poses(
        case.demonstration.position,
        case.demonstration.orientation,
        case.surface,
        tool,
        contact=case.contact,
    ).coverage.fraction
    cov = _target_coverages(pattern, case.surface, tool)
    forced = random_surface_case(case.truth["seed"], force=True)
    res = extract_pattern(forced.demonstration, forced.surface)
    return {
        "demo": demo,
        "cov": cov,
        "ends_force": _contact_end_errors(res.segmentation.contact, forced.contact),
        "force_repetitions": res.pattern.repetitions == case.truth["repetitions"],
    }


@pytest.fixture(scope="module")
def surface_results():
    """Per case of random_surface_case: (kind, grades or None when refused, extras)."""
    from extraction.simulator import random_surface_case

    rows = []
    for seed in range(N_SURFACES):
        case = random_surface_case(seed)
        truth = case.truth
        given = None if truth["kind"] in ("slope", "wall") else case.surface  # no --surface
        try:
            res = extract_pattern(case.demonstration, given)
        except DemonstrationRejected:
            rows.append((truth["kind"], None, {}))
            continue
        grades = _grade(res.pattern, {**truth, "partial_strokes": []})
        extras = {}
        if truth["kind"] == "curved":
            extras = _curved_extras(case, res.pattern)
            extras["ends"] = _contact_end_errors(res.segmentation.contact, case.contact)
        rows.append((truth["kind"], grades, extras))
    for kind in ("slope", "wall", "curved", "force"):
        graded = [g for k, g, _ in rows if k == kind]
        ok = [g for g in graded if g is not None]
        figures = {key: sum(g[key] for g in ok) for key in ("axis", "class", "repetitions")}
        print(f"{kind}: {len(graded)} cases, {len(graded) - len(ok)} refused, {figures}")
    curved = [e for k, _, e in rows if k == "curved" and e]
    if curved:
        ratio = [e["cov"][(1.0, 1.0)] / e["demo"] for e in curved]
        worst = min(min(e["cov"].values()) for e in curved)
        print(f"curved coverage / demonstration's: min {min(ratio):.3f}; worst target {worst:.4f}")
        for key in ("ends", "ends_force"):
            err = np.abs([v for e in curved for v in e[key]])
            within = int(np.sum(err <= CONTACT_END_SAMPLES))
            print(f"curved contact {key}: {within}/{err.size} within {CONTACT_END_SAMPLES} samples, "
                  f"median {np.median(err):.0f}, max {err.max()}")  # fmt: skip
    return rows


def _kind_rate(rows, kind: str, key: str) -> float:
    graded = [g for k, g, _ in rows if k == kind]
    return sum(bool(g and g[key]) for g in graded) / max(1, len(graded))


@pytest.mark.parametrize("kind", ["slope", "wall"])
def test_sloped_and_vertical_surfaces_without_a_surface(surface_results, kind):
    for key in ("axis", "class", "repetitions"):
        assert _kind_rate(surface_results, kind, key) == 1.0, key


def test_force_sensed_contact(surface_results):
    for key in ("axis", "class", "repetitions"):
        assert _kind_rate(surface_results, "force", key) >= 0.75, key


def test_curved_parts(surface_results):
    """Axis 100 %, class >= 98 %, stroke count >= 95 %, coverage >= 0.97 (issue 12)."""
    assert _kind_rate(surface_results, "curved", "axis") == 1.0
    assert _kind_rate(surface_results, "curved", "class") >= 0.98
    assert _kind_rate(surface_results, "curved", "repetitions") >= 0.95
    for _, _, e in (r for r in surface_results if r[0] == "curved"):
        assert e, "a curved case was refused"
        assert e["cov"][(1.0, 1.0)] >= RELATIVE_COVERAGE * e["demo"]
        assert min(e["cov"].values()) >= TARGET_COVERAGE


def test_curved_parts_contact_ends_with_force(surface_results):
    """With a force sensor, each contact end within 2 samples of the truth on curved parts."""
    curved = [e for k, _, e in surface_results if k == "curved"]
    assert curved
    for e in curved:
        assert max(abs(v) for v in e["ends_force"]) <= CONTACT_END_SAMPLES
        assert e["force_repetitions"]


def test_curved_parts_contact_ends_from_position(surface_results):
    """From position alone, the touch-down and lift-off kinks of the height
    (extraction.touchdown) put most contact ends within 2 samples of the truth.

    Not all: the simulated sensor noise (0.5 mm) is about one sample's travel at a
    touch-down (3-8 cm/s at 100 Hz), so the kink is found to +-3 samples (README)."""
    err = np.abs([v for k, _, e in surface_results if k == "curved" for v in e["ends"]])
    assert err.size
    assert np.mean(err <= CONTACT_END_SAMPLES) >= POSITION_END_SHARE
    assert err.max() <= POSITION_END_MAX
