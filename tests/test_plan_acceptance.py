"""Acceptance of the planner: seeded random reachable surfaces, every plan checked independently.

``CLEANPLAN_N_PLAN`` cases (default 50; 200 or 1000 for a release check). Each case is a
surface of random size, pose and height inside the PR2 right arm's reachable region
(torso at the robot file's default, the tool facing the surface) whose table stands clear
of the PR2's base footprint (``cleanplan reach`` and ``plan`` refuse a base under the
table, exit 2; 14 of the first 50 draws were up to 3.5 cm over it and are drawn again), cleaned with the
pattern of one of the six sample demonstrations (tools in turn). Every case must either

* plan, and its plan file pass :func:`planner.check.check_plan` with the checker's
  default tolerances (contact <= 0.5 mm, tilt <= 1 deg, velocity and acceleration
  <= 1.001 x limits on a 1 kHz resampling, ...) and the plan's own 1 kHz proof claim
  jerk-limited strokes (``report.timings.jerk_limited``, stroke jerk <= 1.001 x the
  limit; transitions are Ruckig's), with both the checker's coverage (a
  disc of the tool's width swept along the contact samples) and the plan's own
  reported coverage >= :data:`COVERAGE_MIN`; or
* end in a typed error: :class:`~planner.errors.UnreachableWaypoint` (with a waypoint
  index and position) or :class:`~planner.errors.TimingInfeasible` (with a segment).

Anything else is a crash. Typed errors are counted separately and bounded
(:data:`MAX_UNREACHABLE_RATE`, :data:`MAX_TIMING_INFEASIBLE_RATE`).

For speed the default run draws sides up to ``CLEANPLAN_PLAN_MAX_SIDE`` (default
0.35 m); set it to 0.5 for the full 0.15-0.5 m range. Set ``CLEANPLAN_PLAN_REPORT`` to
a file name to get the per-case records and the summary as JSON.
"""

from __future__ import annotations

import json
import math
import os
import time
import traceback
from dataclasses import asdict, dataclass, field
from importlib.resources import files
from pathlib import Path

import numpy as np
import pytest
import yaml

from extraction import CleaningPattern, Surface, extract_pattern, load_demonstration, load_surface
from planner.check import check_plan
from planner.errors import TimingInfeasible, UnreachableWaypoint
from planner.pipeline import (
    CLEARANCE_FLOOR,
    CLEARANCE_SLACK,
    PlanOptions,
    clearance_waypoints,
    plan_pattern,
    write_plan,
)
from planner.reach.footprint import base_clear_of_table

N_CASES = int(os.environ.get("CLEANPLAN_N_PLAN", "50"))
MAX_SIDE = float(os.environ.get("CLEANPLAN_PLAN_MAX_SIDE", "0.35"))
REPORT = os.environ.get("CLEANPLAN_PLAN_REPORT")

#: Seed of the suite (case i uses ``default_rng([SUITE_SEED, i])``).
SUITE_SEED = 2024
TOOLS = ("sweeper", "squeegee", "lint_roller", "duster", "sponge", "scrubber")
SAMPLES = files("extraction.samples")
ROBOTS = files("planner.robots")

#: Surface sides are drawn from [MIN_SIDE, MAX_SIDE] [m].
MIN_SIDE = 0.15
#: Surface yaw is drawn from [-MAX_YAW, MAX_YAW] [rad].
MAX_YAW = 0.3
#: Surface heights (world z of the plane) [m].
HEIGHT = (0.55, 0.65)
#: Reachable region of the contact point (torso 0.15 m, tool down): x range [m] and the
#: y range at the near (x = 0.40) and far (x = 0.70) edge, linear in between [m]. Inside
#: the PR2's soft limits the elbow folds to -2.12 rad, not -2.32: the near edge was at
#: x = 0.30 to its <limit>, and 19 of 200 draws then ended UnreachableWaypoint with the
#: elbow at its limit, every one at x <= 0.38 (the old line's y range at x = 0.40 is kept).
REGION_X = (0.40, 0.70)
REGION_Y_NEAR = (-0.76, 0.19)
REGION_Y_FAR = (-0.50, 0.15)

#: Required covered fraction, by the checker's disc sweep and by the plan's report.
COVERAGE_MIN = 0.97
#: Bounds on the typed-error rates of the suite (the region is sampled to be reachable).
MAX_UNREACHABLE_RATE = 0.10
MAX_TIMING_INFEASIBLE_RATE = 0.02
#: The checker's default limits, restated so the suite fails if they are loosened.
CONTACT_MAX = 0.5e-3
TILT_MAX = math.radians(1.0)
LIMIT_FACTOR = 1.001
#: Executed stroke time may undercut TOPP-RA's optimum by this fraction (grid
#: discretisation of the optimum) and the contact-length bound by float noise only.
OPTIMUM_SLACK = 0.01
LOWER_BOUND_SLACK = 1e-6


def region_y(x: float) -> tuple[float, float]:
    """Reachable y range [m] at x [m] (linear between the near and far edges)."""
    f = (x - REGION_X[0]) / (REGION_X[1] - REGION_X[0])
    lo = REGION_Y_NEAR[0] + f * (REGION_Y_FAR[0] - REGION_Y_NEAR[0])
    hi = REGION_Y_NEAR[1] + f * (REGION_Y_FAR[1] - REGION_Y_NEAR[1])
    return lo, hi


def in_region(x: float, y: float) -> bool:
    if not REGION_X[0] <= x <= REGION_X[1]:
        return False
    lo, hi = region_y(x)
    return lo <= y <= hi


#: The PR2's base footprint [length, width] [m] at its base pose [0, 0, 0] (robots/pr2.yaml).
PR2_FOOTPRINT = np.array(yaml.safe_load((ROBOTS / "pr2.yaml").read_text())["footprint"])


def random_surface(rng: np.random.Generator, max_side: float = MAX_SIDE) -> Surface:
    """A surface whose four corners lie in the reachable region and whose table's floor
    footprint is clear of the base's (rejection sampling)."""
    while True:
        length, width = rng.uniform(MIN_SIDE, max_side, 2)
        yaw = rng.uniform(-MAX_YAW, MAX_YAW)
        z = rng.uniform(*HEIGHT)
        centre = np.array([rng.uniform(*REGION_X), rng.uniform(REGION_Y_NEAR[0], REGION_Y_NEAR[1])])
        rot = np.array([[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]])
        origin = centre - rot @ np.array([length / 2, width / 2])
        corners = [origin + rot @ np.array([a, b]) for a in (0.0, length) for b in (0.0, width)]
        if all(in_region(float(c[0]), float(c[1])) for c in corners):
            surface = Surface(size=(length, width), origin=(origin[0], origin[1], z), yaw=yaw)
            if base_clear_of_table(np.zeros(3), PR2_FOOTPRINT, surface):
                return surface


@dataclass
class CaseOutcome:
    """What one case gave; ``outcome`` is passed, failed, unreachable, timing or crash."""

    case: int
    tool: str
    surface: dict
    outcome: str
    message: str = ""
    failed: list[str] = field(default_factory=list)
    plan_seconds: float = math.nan
    check_seconds: float = math.nan
    coverage_check: float = math.nan
    coverage_plan: float = math.nan
    contact: float = math.nan
    tilt: float = math.nan
    velocity: float = math.nan
    acceleration: float = math.nan
    stroke_jerk: float = math.nan
    jerk_limited: bool = False
    duration: float = math.nan
    stroke_executed: float = math.nan
    stroke_optimum: float = math.nan
    lower_bound: float = math.nan
    transition_time: float = math.nan
    raised_vias: int = 0
    finite: bool = True


@pytest.fixture(scope="module")
def patterns() -> dict[str, CleaningPattern]:
    """The six sample patterns, extracted once per session."""
    training = load_surface(str(SAMPLES / "training.yaml"))
    return {
        t: extract_pattern(load_demonstration(str(SAMPLES / f"{t}.csv")), training).pattern
        for t in TOOLS
    }


def run_case(
    i: int, patterns: dict[str, CleaningPattern], folder: Path, max_side: float = MAX_SIDE
) -> CaseOutcome:
    """Plan, write and check case ``i``; every exception is classified, none escapes."""
    rng = np.random.default_rng([SUITE_SEED, i])
    surface = random_surface(rng, max_side)
    tool = TOOLS[i % len(TOOLS)]
    out = CaseOutcome(i, tool, surface.to_dict(), "crash")
    t0 = time.perf_counter()
    try:
        plan = plan_pattern(patterns[tool], surface, PlanOptions(tool=tool))
    except UnreachableWaypoint as exc:
        typed = exc.index >= 0 and len(exc.position) == 3 and np.all(np.isfinite(exc.position))
        out.outcome = "unreachable" if typed else "crash"
        out.message = str(exc)
        return out
    except TimingInfeasible as exc:
        out.outcome = "timing" if exc.segment >= 0 and exc.status else "crash"
        out.message = str(exc)
        return out
    except Exception:
        out.message = traceback.format_exc()
        return out
    out.plan_seconds = time.perf_counter() - t0
    try:
        traj = plan.trajectory
        out.finite = bool(
            np.all(np.isfinite(traj.positions))
            and np.all(np.isfinite(traj.velocities))
            and np.all(np.isfinite(traj.accelerations))
            and math.isfinite(plan.coverage)
        )
        file = folder / f"case{i}.json"
        t0 = time.perf_counter()
        write_plan(plan, file)
        report = check_plan(file)
        out.check_seconds = time.perf_counter() - t0
        timing = plan.timing_report
        out.failed = report.failed
        out.coverage_check = report["coverage"].value
        out.coverage_plan = plan.coverage
        out.contact = report["contact_distance"].value
        out.tilt = report["contact_tilt"].value
        out.velocity = report["velocity_resampled"].value
        out.acceleration = report["acceleration_resampled"].value
        # the plan's own 1 kHz proof of the jerk (the checker only reports it)
        out.stroke_jerk = float(timing["proof"]["stroke_jerk_ratio"])
        out.jerk_limited = bool(timing["jerk_limited"])
        out.duration = traj.duration
        out.stroke_executed = float(sum(s["executed"] for s in timing["strokes"]))
        out.stroke_optimum = float(sum(s["optimum"] for s in timing["strokes"]))
        out.lower_bound = float(sum(s["lower_bound"] for s in timing["strokes"]))
        out.transition_time = float(timing["transition_time"])
        # The tiling gives two lift points per stroke; the rest are clearance via points.
        out.raised_vias = int(np.count_nonzero(plan.path.stroke < 0)) - 2 * plan.path.n_strokes
        out.finite = out.finite and report["finite"].passed
        file.unlink()
    except Exception:
        out.message = traceback.format_exc()
        return out
    good = (
        report.passed
        and out.finite
        and out.contact <= CONTACT_MAX
        and out.tilt <= TILT_MAX
        and out.velocity <= LIMIT_FACTOR
        and out.acceleration <= LIMIT_FACTOR
        and out.jerk_limited
        and out.stroke_jerk <= LIMIT_FACTOR
        and out.coverage_check >= COVERAGE_MIN
        and out.coverage_plan >= COVERAGE_MIN
        and out.stroke_executed >= (1.0 - OPTIMUM_SLACK) * out.stroke_optimum
        and out.stroke_executed >= (1.0 - LOWER_BOUND_SLACK) * out.lower_bound
    )
    out.outcome = "passed" if good else "failed"
    return out


def summarize(results: list[CaseOutcome], seconds: float) -> dict:
    """Rates, worst values and timing ratios of a suite run."""
    n = len(results)
    ok = [r for r in results if r.outcome in ("passed", "failed")]

    def worst(key: str, fn=max) -> float | None:
        vals = [getattr(r, key) for r in ok]
        return float(fn(vals)) if vals else None

    def stats(vals: list[float]) -> dict[str, float] | None:
        if not vals:
            return None
        a = np.asarray(vals)
        return {"mean": float(a.mean()), "max": float(a.max()), "min": float(a.min())}

    count = {k: sum(r.outcome == k for r in results) for k in ("passed", "failed")}
    count.update({k: sum(r.outcome == k for r in results) for k in ("unreachable", "timing")})
    count["crash"] = sum(r.outcome == "crash" for r in results)
    return {
        "cases": n,
        "seconds": round(seconds, 1),
        "counts": count,
        "rates": {k: v / n for k, v in count.items()} if n else {},
        "worst": {
            "contact_m": worst("contact"),
            "tilt_deg": None if not ok else math.degrees(worst("tilt")),
            "velocity_x_limit": worst("velocity"),
            "acceleration_x_limit": worst("acceleration"),
            "stroke_jerk_x_limit": worst("stroke_jerk"),
            "coverage_check_min": worst("coverage_check", min),
            "coverage_plan_min": worst("coverage_plan", min),
        },
        "cases_with_raised_vias": sum(r.raised_vias > 0 for r in ok),
        "raised_vias": sum(r.raised_vias for r in ok),
        "plan_seconds": stats([r.plan_seconds for r in ok]),
        "check_seconds": stats([r.check_seconds for r in ok]),
        "stroke_executed_over_optimum": stats(
            [r.stroke_executed / r.stroke_optimum for r in ok if r.stroke_optimum > 0]
        ),
        "duration_over_optimum_plus_transitions": stats(
            [r.duration / (r.stroke_optimum + r.transition_time) for r in ok]
        ),
        "stroke_executed_over_lower_bound": stats(
            [r.stroke_executed / r.lower_bound for r in ok if r.lower_bound > 0]
        ),
        "duration_over_lower_bound": stats(
            [r.duration / r.lower_bound for r in ok if r.lower_bound > 0]
        ),
        "not_passed": [
            {"case": r.case, "tool": r.tool, "outcome": r.outcome, "failed": r.failed}
            | {"message": r.message.strip().splitlines()[-1][:300] if r.message else ""}
            for r in results
            if r.outcome != "passed"
        ],
    }


def test_random_reachable_surfaces_plan_and_pass_the_check(patterns, tmp_path):
    t0 = time.perf_counter()
    results = [run_case(i, patterns, tmp_path) for i in range(N_CASES)]
    summary = summarize(results, time.perf_counter() - t0)
    text = json.dumps(summary, indent=1)
    print(text)
    if REPORT:
        Path(REPORT).write_text(
            json.dumps({"summary": summary, "cases": [asdict(r) for r in results]}, indent=1)
        )
    counts = summary["counts"]
    crashes = [r.message for r in results if r.outcome == "crash"]
    assert counts["crash"] == 0, crashes[0]
    assert all(r.finite for r in results), text
    assert counts["failed"] == 0, text
    assert counts["unreachable"] <= MAX_UNREACHABLE_RATE * N_CASES, text
    assert counts["timing"] <= MAX_TIMING_INFEASIBLE_RATE * N_CASES, text
    assert counts["passed"] >= 0.85 * N_CASES, text


def test_suite_cases_are_reachable_by_construction():
    """Every drawn surface lies in the sampled region, of the drawn size and height."""
    for i in range(200):
        s = random_surface(np.random.default_rng([SUITE_SEED, i]), 0.5)
        assert MIN_SIDE <= min(s.size) and max(s.size) <= 0.5
        assert HEIGHT[0] <= s.origin[2] <= HEIGHT[1] and abs(s.yaw) <= MAX_YAW
        for a in (0.0, s.size[0]):
            for b in (0.0, s.size[1]):
                p = s.to_world(np.array([[a, b, 0.0]]))[0]
                assert in_region(p[0], p[1]), (i, p)
        assert base_clear_of_table(np.zeros(3), PR2_FOOTPRINT, s), i


# ------------------------------------------------------------------ regression tests


def _assert_clear_and_checked(plan, tmp_path) -> None:
    """The plan passes the check, and no transition leg dips below the clearance floor."""
    write_plan(plan, tmp_path / "plan.json")
    report = check_plan(tmp_path / "plan.json")
    assert report.passed, report.table()
    assert report["transfer_above"].passed
    left = clearance_waypoints(plan.ik, plan.path, plan.robot, plan.tool, plan.surface)
    assert left == [], f"legs still below {CLEARANCE_FLOOR - CLEARANCE_SLACK} m: {left}"


def test_approach_from_rest_dipped_below_the_training_surface(patterns, tmp_path):
    """Bug: the approach leg rest -> first lift point (a straight joint-space line) passed
    1.8 cm below the training surface with the lint roller: TimingInfeasible "transition
    leg 0 dips 0.0179 m below the surface". The pipeline now adds a raised via point."""
    training = load_surface(str(SAMPLES / "training.yaml"))
    plan = plan_pattern(patterns["lint_roller"], training, PlanOptions(tool="lint_roller"))
    _assert_clear_and_checked(plan, tmp_path)


def test_long_transfer_sagged_below_the_surface(patterns, tmp_path):
    """Bug: a duster's transfer between the lift points above two strokes' ends (5 cm up,
    a straight joint line over ~0.3 m) sagged 3.5 mm below the surface: TimingInfeasible
    "transition leg 2 dips 0.0035 m below the surface"."""
    surface = Surface(
        size=(0.2006671457996956, 0.28249976347190725),
        origin=(0.4581985036017827, -0.2362450632752035, 0.611620963092457),
        yaw=-0.14446569333305853,
    )
    plan = plan_pattern(patterns["duster"], surface, PlanOptions(tool="duster"))
    _assert_clear_and_checked(plan, tmp_path)


def test_clear_paths_get_no_extra_via_points(patterns):
    """A path whose legs all clear the surface is planned as tiled (no extra stops)."""
    from planner.pipeline import choose_tool, tiling_footprint
    from planner.tiling import synthesize

    training = load_surface(str(SAMPLES / "training.yaml"))
    tool = choose_tool(patterns["sweeper"], "sweeper")
    width, depth = tiling_footprint(tool)
    tiled = synthesize(patterns["sweeper"], training, tool_width=width, tool_depth=depth)
    plan = plan_pattern(patterns["sweeper"], training, PlanOptions(tool="sweeper"))
    assert len(plan.path) == len(tiled)
    np.testing.assert_array_equal(plan.path.position, tiled.position)


# ----------------------------------------- Jacobians the tracking uses, in unwrapped angles
# tests/test_ik_jacobian.py differentiates along pin.integrate(q, e); the tracking steps
# the unwrapped angles (theta + dq, then RobotModel.to_config), and the pipeline's
# clearance and coverage use RobotModel.fk_many. These check those paths too.

JAC_EPS = 1e-6  #: central-difference step [rad]
JAC_TOL = 1e-6  #: agreement of analytic and central-difference derivatives


def _unwrapped_configs(robot, count: int = 8, seed: int = 11) -> list[np.ndarray]:
    """Angles within limits; continuous joints at +-pi, multiples of 2 pi and beyond."""
    rng = np.random.default_rng(seed)
    lo = np.where(robot.continuous, -4.0 * math.pi, robot.lower)
    hi = np.where(robot.continuous, 4.0 * math.pi, robot.upper)
    out = [lo + (hi - lo) * rng.random(robot.nv) for _ in range(count)]
    mid = 0.5 * (np.nan_to_num(robot.lower) + np.nan_to_num(robot.upper))
    for v in (math.pi - 1e-7, -math.pi + 1e-7, math.pi, -3.0 * math.pi, 5.0 * math.pi - 1e-7):
        a = mid.copy()
        a[robot.continuous] = v
        out.append(a)
    return out


@pytest.fixture(scope="module")
def problem():
    from planner.ik import IKParams
    from planner.ik.tracking import _Problem
    from planner.pipeline import get_robot
    from planner.tools import get_tool

    robot = get_robot()
    return {
        cls: _Problem(robot, get_tool(name).offset, IKParams(), cls)
        for cls, name in (("unidirectional", "squeegee"), ("omnidirectional", "sponge"))
    }


def test_contact_jacobian_is_the_derivative_in_unwrapped_angles(problem):
    import pinocchio as pin

    kin = problem["unidirectional"].kin
    robot = kin.robot
    for theta in _unwrapped_configs(robot):
        _, _, jac = kin.evaluate(robot.to_config(theta))
        fd = np.empty((6, robot.nv))
        for i in range(robot.nv):
            e = np.zeros(robot.nv)
            e[i] = JAC_EPS
            pp, rp = kin.pose(robot.to_config(theta + e))
            pm, rm = kin.pose(robot.to_config(theta - e))
            fd[:3, i] = (pp - pm) / (2 * JAC_EPS)
            fd[3:, i] = pin.log3(rp @ rm.T) / (2 * JAC_EPS)
        np.testing.assert_allclose(jac, fd, atol=JAC_TOL, err_msg=str(theta))


def test_step_rows_are_derivatives_along_unwrapped_steps_across_pi(problem):
    """The assembled QP's task rows predict the exact normalised errors after theta +- dq,
    dq crossing +-pi on the continuous joints (central difference: O(|dq|^3))."""
    rng = np.random.default_rng(12)
    for cls, prob in problem.items():
        solver, robot = prob.solver, prob.robot
        for theta in _unwrapped_configs(robot, count=4, seed=13):
            for contact in (True, False):
                p, r, _ = solver.kin.evaluate(robot.to_config(theta))
                goal_p = p + rng.normal(0.0, 2e-3, 3)
                goal_r = r @ pin_exp(rng.normal(0.0, 0.01, 3))

                args = (solver, goal_p, goal_r, contact)
                a, _ = _rows_at(theta, *args)
                dq = rng.normal(0.0, 1e-5, robot.nv)
                dq[robot.continuous] = 2e-5  # crosses pi where theta sits just below it
                _, ep = _rows_at(theta + dq, *args)
                _, em = _rows_at(theta - dq, *args)
                predicted = a @ dq
                scale = max(1.0, float(np.abs(predicted).max()))
                np.testing.assert_allclose(
                    (ep - em) / 2 / scale, predicted / scale, atol=1e-6, err_msg=f"{cls} {theta}"
                )


def _rows_at(theta, solver, goal_p, goal_r, contact) -> tuple[np.ndarray, np.ndarray]:
    """(stacked task row matrices, normalised errors = -targets) at unwrapped ``theta``."""
    robot = solver.kin.robot
    st = solver.state(theta, robot.to_config(theta), None, 0.0, goal_p, goal_r, contact)
    got = [task.rows(st) for task in solver.tasks]
    return np.vstack([g.matrix for g in got]), np.concatenate([-g.target for g in got])


def test_fk_many_agrees_with_the_ik_kinematics(problem):
    """Coverage and clearance (RobotModel.fk_many) see the pose the IK tracked."""
    kin = problem["omnidirectional"].kin
    robot = kin.robot
    configs = np.array(_unwrapped_configs(robot))
    pos, rot = robot.fk_many(configs, problem_offset("sponge"))
    for k, theta in enumerate(configs):
        p, r = kin.pose(robot.to_config(theta))
        np.testing.assert_allclose(pos[k], p, atol=1e-12)
        np.testing.assert_allclose(rot[k], r, atol=1e-12)


def pin_exp(w: np.ndarray) -> np.ndarray:
    import pinocchio as pin

    return pin.exp3(w)


def problem_offset(name: str) -> np.ndarray:
    from planner.tools import get_tool

    return np.asarray(get_tool(name).offset, dtype=float)
