#!/usr/bin/env python3
"""Benchmarks of cleanplan: speed targets from the issues, measured as ratios in one run.

Usage::

    python scripts/bench.py                 # all benchmarks, table to stdout
    python scripts/bench.py --write         # ... and BENCHMARKS.md (atomically)
    python scripts/bench.py --quick         # a small subset (the smoke test runs this)
    python scripts/bench.py --repeat 9      # more repeats per timing (default 5)
    python scripts/bench.py --only pink --only dense   # only these sections

Exit status: 0 when every target row is PASS, 1 when one is FAIL (listed on stderr).

Principles: the machine is shared and noisy, so every timing is repeated and quoted as
its median (and min); comparisons are ratios of two measurements taken in the same
process on the same input (our IK against pink's differential IK on the same path).
Inputs are deterministic (fixed seeds). Speed targets live here, never in unit tests.

Benchmarks:
    1. load + extraction + tiling of a 60 s, 100 Hz simulated sponge demonstration.
    2. the standard plan (sponge sample pattern on a 0.35 x 0.30 m surface) and a dense
       variant of >= 5000 waypoints: per-stage times, IK waypoints per second.
    3. our IK against pink (same model, limits, tolerances, path) on a sweeper path
       (primary) and the sponge path, pink with every installed qpsolvers backend of
       :data:`PINK_SOLVERS` (``pip install '.[bench]'`` installs them); the verdicts are
       against the fastest, like for like twice: both avoiding the same self-collisions
       (pink with its ``SelfCollisionBarrier`` on our scene's convex hulls and pairs) and
       neither avoiding any. Ours with collision avoidance against pink without is info.
    4. executed duration against the per-stroke TOPP-RA optimum plus the lifts, and
       against the lower bound (contact length / cleaning speed).
    5. batch scaling and reach maps, when ``planner.batch`` / ``planner.reach`` exist.
    6. ``cleanplan check`` of a plan file against planning it (PR2 standard and dense,
       UR5), in turns in one process.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import datetime
import io
import json
import math
import os
import platform
import statistics
import sys
import tempfile
import time
import traceback
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib import metadata
from importlib.resources import files
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from extraction import Surface, extract_pattern, load_demonstration, load_surface
from extraction.demonstration import save_demonstration_csv
from extraction.simulator import simulate
from planner.ik import IKParams, solve_ik
from planner.ik.collision_scene import CollisionScene
from planner.ik.smoothing import SmoothingParams
from planner.ik.targets import make_targets
from planner.path import SurfacePath
from planner.pipeline import (
    PlanOptions,
    choose_tool,
    get_robot,
    plan_pattern,
    tiling_footprint,
)
from planner.robot import CONTACT_FRAME, RobotModel
from planner.threads import one_blas_thread
from planner.tiling import TilingParams, synthesize
from planner.timing import TimingParams

ROOT = Path(__file__).resolve().parents[1]
#: Where ``--write`` puts the report.
REPORT = ROOT / "BENCHMARKS.md"

# ----------------------------------------------------------------------------- inputs
#: Seed of the simulated 60 s demonstration (benchmark 1).
DEMO_SEED = 105
#: Training surface of the 60 s demonstration [m]: 0.3 x 0.6 m gives 4 spiral strokes
#: and 6007 samples at 100 Hz (60.06 s), the issue's "60 s, 100 Hz" demonstration.
LONG_DEMO_SURFACE = Surface(size=(0.30, 0.60), origin=(0.38, -0.50, 0.65), yaw=0.0)
#: The standard planning problem's target: 0.35 x 0.30 m the PR2's right arm reaches.
STANDARD_SURFACE = Surface(size=(0.35, 0.30), origin=(0.38, -0.45, 0.65), yaw=0.0)
#: Waypoint spacing of the dense variant [m]: 0.8 mm turns the standard sponge path
#: (about 4.7 m of contact) into more than 5000 waypoints.
DENSE_STEP = 0.0008
#: Waypoints the dense variant must have (the issue's ">= 5000 waypoints").
DENSE_MIN_WAYPOINTS = 5000

# ---------------------------------------------------------------------------- targets
#: Load + extraction + tiling of the 60 s demonstration [s].
TARGET_EXTRACTION = 0.2
#: Extraction of a 60 s, 100 Hz continuous (no lift) demonstration, surface given [s].
TARGET_CONTINUOUS_EXTRACTION = 0.1
#: Training surface of that demonstration [m]: 0.3 x 0.7 m gives 4 spiral strokes wiped
#: back and forth without lifting, 6118 samples at 100 Hz (61.2 s).
CONTINUOUS_DEMO_SURFACE = Surface(size=(0.30, 0.70), origin=(0.38, -0.50, 0.65), yaw=0.0)
#: Whole plan of >= 5000 waypoints, median [s].
TARGET_DENSE_PLAN = 0.5
#: Our IK per waypoint must be at least this many times faster than pink's [-] (aim 10).
TARGET_IK_SPEEDUP = 3.0
#: Aspirational speed-up over pink [-].
AIM_IK_SPEEDUP = 10.0
#: Our IK including its seed search must be at least this many times faster than pink's
#: tracking alone (from our seed) [-].
TARGET_IK_SEED_SPEEDUP = 1.5
#: Executed duration of the default (jerk-limited) plan over (per-stroke TOPP-RA optimum
#: without jerk + lifts) [-].
TARGET_DURATION_RATIO = 1.06
#: The samples whose duration ratio has a target (the scrubber is measured, info).
DURATION_TARGET_TOOLS = ("sponge", "sweeper")
#: Batch: wall time with 2 workers over 1 worker [-].
TARGET_BATCH_SCALING = 0.65
#: Batch: per-job overhead over planning time [-].
TARGET_BATCH_OVERHEAD = 0.10
#: Batch: Dask LocalCluster within this of the local pool [-].
TARGET_DASK_GAP = 0.15
#: Reach map of 2 m x 1 m at 2 cm (5000 points), median [s].
TARGET_REACH_MAP = 0.5
#: ``cleanplan check`` of a plan (reading its file included) over planning it [-]: the
#: check must be no slower than the planning.
TARGET_CHECK_RATIO = 1.0
#: Base planning [s].
TARGET_BASE_PLANNING = 10.0

# ------------------------------------------------------------------------ pink setup
#: pink's QP iterations allowed per goal before it is counted as missed [-]: the same
#: cap as our IK where a run starts (``IKParams.stroke_start_iterations``), everywhere.
PINK_MAX_ITERATIONS = IKParams().stroke_start_iterations
#: QP backends pink is run with (through qpsolvers), when installed: every one pink's
#: ``solve_ik`` supports for its dense QP here. pink's own examples pick DAQP when it is
#: installed; the headline uses whichever is fastest in the run.
PINK_SOLVERS = ("daqp", "proxqp", "quadprog", "osqp")
#: Waypoints of the --quick pink comparison (a prefix of the sponge path) [-].
QUICK_PINK_WAYPOINTS = 150


# ------------------------------------------------------------------------ the report
@dataclass
class Row:
    """One line of the result table."""

    section: str
    name: str
    value: str
    minimum: str = ""
    target: str = ""
    ratio: str = ""
    status: str = "info"


@dataclass
class Report:
    rows: list[Row] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    def add(self, *args: Any, **kwargs: Any) -> None:
        self.rows.append(Row(*args, **kwargs))

    def note(self, text: str) -> None:
        self.notes.append(text)


def verdict(ok: bool) -> str:
    return "PASS" if ok else "FAIL"


def timed(fn: Callable[[], Any], repeat: int) -> tuple[list[float], Any]:
    """Wall-clock seconds of ``repeat`` calls of ``fn`` and the last result."""
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return times, out


def med(values: list[float]) -> float:
    return float(statistics.median(values))


def fmt_s(seconds: float) -> str:
    if seconds < 1e-3:
        return f"{seconds * 1e6:.0f} µs"
    if seconds < 1.0:
        return f"{seconds * 1e3:.1f} ms"
    return f"{seconds:.2f} s"


def machine() -> dict[str, str]:
    """The machine and the versions the numbers depend on."""
    out = {
        "cpu count": str(os.cpu_count()),
        "cpu": platform.processor() or platform.machine(),
        "python": platform.python_version(),
        "platform": platform.platform(),
    }
    with contextlib.suppress(OSError):
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                out["cpu"] = line.split(":", 1)[1].strip()
                break
    for dist in ("numpy", "scipy", "pin", "osqp", "toppra", "ruckig", "pin-pink", "qpsolvers"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = "absent"
    with contextlib.suppress(OSError):
        out["load average"] = " ".join(f"{v:.2f}" for v in os.getloadavg())
    out["BLAS threads"] = "1 for every row (planner.threads.one_blas_thread), pink included"
    return out


# ------------------------------------------------------------------------- problems
def sample_pattern(tool: str):
    """The bundled sample demonstration of ``tool``, extracted on the training surface."""
    samples = files("extraction.samples")
    demo = load_demonstration(samples / f"{tool}.csv")
    surface = load_surface(samples / "training.yaml")
    return extract_pattern(demo, surface).pattern


def standard_path(tool_name: str, step: float | None = None) -> tuple[SurfacePath, Any]:
    """The tiled standard path of ``tool_name``'s sample pattern and the tool."""
    pattern = sample_pattern(tool_name)
    tool = choose_tool(pattern, tool_name)
    width, depth = tiling_footprint(tool)
    params = TilingParams() if step is None else TilingParams(resample_step=step)
    path = synthesize(pattern, STANDARD_SURFACE, params, tool_width=width, tool_depth=depth)
    return path, tool


# ----------------------------------------------------------------- 1: extraction
def bench_extraction(report: Report, repeat: int) -> None:
    sim = simulate("sponge", seed=DEMO_SEED, surface=LONG_DEMO_SURFACE, application_axis="y")
    demo0 = sim.demonstration
    tool = choose_tool(extract_pattern(demo0).pattern, "sponge")
    width, depth = tiling_footprint(tool)
    with tempfile.TemporaryDirectory() as tmp:
        csv = Path(tmp) / "demo.csv"
        save_demonstration_csv(demo0, csv)
        t_load, demo = timed(lambda: load_demonstration(csv), repeat)
    t_ext, res = timed(lambda: extract_pattern(demo), repeat)
    t_tile, path = timed(
        lambda: synthesize(
            res.pattern, STANDARD_SURFACE, TilingParams(), tool_width=width, tool_depth=depth
        ),
        repeat,
    )
    total = [a + b + c for a, b, c in zip(t_load, t_ext, t_tile, strict=True)]
    sec = "1 extraction"
    label = f"{len(demo)} samples, {demo.duration:.1f} s"
    report.add(sec, f"load CSV ({label})", fmt_s(med(t_load)), fmt_s(min(t_load)))
    report.add(
        sec,
        f"extract_pattern, surface estimated ({res.pattern.repetitions} strokes)",
        fmt_s(med(t_ext)),
        fmt_s(min(t_ext)),
    )
    report.add(
        sec,
        f"synthesize on 0.35 x 0.30 m ({len(path)} waypoints)",
        fmt_s(med(t_tile)),
        fmt_s(min(t_tile)),
    )
    report.add(
        sec,
        "load + extraction + tiling",
        fmt_s(med(total)),
        fmt_s(min(total)),
        f"< {fmt_s(TARGET_EXTRACTION)}",
        f"{med(total) / TARGET_EXTRACTION:.2f} of budget",
        verdict(med(total) < TARGET_EXTRACTION),
    )
    cont = simulate(
        "sponge", seed=DEMO_SEED, surface=CONTINUOUS_DEMO_SURFACE, application_axis="y",
        turns="contact",
    )  # fmt: skip
    t_cont, res_c = timed(lambda: extract_pattern(cont.demonstration, cont.surface), repeat)
    report.add(
        sec,
        f"extract_pattern, continuous demo without lifts ({len(cont.demonstration)} samples, "
        f"{cont.demonstration.duration:.1f} s, {res_c.pattern.repetitions} strokes)",
        fmt_s(med(t_cont)),
        fmt_s(min(t_cont)),
        f"< {fmt_s(TARGET_CONTINUOUS_EXTRACTION)}",
        f"{med(t_cont) / TARGET_CONTINUOUS_EXTRACTION:.2f} of budget",
        verdict(med(t_cont) < TARGET_CONTINUOUS_EXTRACTION),
    )


# ------------------------------------------------------------------- 2: planning
STAGES = ("tiling", "ik", "timing", "coverage")


def bench_plan(report: Report, repeat: int, pattern, label: str, options: PlanOptions, target):
    """Plan ``repeat`` times; rows per stage; returns the last plan."""
    get_robot()  # load the model outside the timed region (a process does it once)
    walls, plans = [], []
    for _ in range(repeat):
        t0 = time.perf_counter()
        plans.append(plan_pattern(pattern, STANDARD_SURFACE, options))
        walls.append(time.perf_counter() - t0)
    plan = plans[-1]
    n = len(plan.path)
    sec = "2 planning"
    for stage in STAGES:
        vals = [p.stage_seconds.get(stage, math.nan) for p in plans]
        share = med(vals) / med(walls)
        report.add(
            sec,
            f"{label}: {stage}",
            fmt_s(med(vals)),
            fmt_s(min(vals)),
            ratio=f"{share:.0%} of plan",
        )
    ik = [p.stage_seconds["ik"] for p in plans]
    report.add(
        sec,
        f"{label}: IK throughput",
        f"{n / med(ik):,.0f} wp/s; {med(ik) / n * 1e6:.0f} µs/wp",
        f"{min(ik) / n * 1e6:.0f} µs/wp",
    )
    status, tgt, ratio = "info", "", ""
    if target is not None:
        status = verdict(med(walls) < target and n >= DENSE_MIN_WAYPOINTS)
        tgt = f"< {fmt_s(target)} for >= {DENSE_MIN_WAYPOINTS} wp"
        ratio = f"{med(walls) / target:.2f} of budget"
    report.add(
        sec,
        f"{label}: whole plan ({n} waypoints, {plan.path.n_strokes} strokes)",
        fmt_s(med(walls)),
        fmt_s(min(walls)),
        tgt,
        ratio,
        status,
    )
    if target is not None and status == "FAIL":
        stage = max(STAGES, key=lambda s: plan.stage_seconds.get(s, 0.0))
        report.note(
            f"{label}: the whole plan takes {med(walls):.2f} s (target {target} s); "
            f"the {stage} stage dominates ({plan.stage_seconds[stage]:.2f} s of it)."
        )
    return plan


# ----------------------------------------------------------------- 3: pink
def task_errors(
    robot: RobotModel, offset, angles: np.ndarray, path: SurfacePath
) -> dict[str, np.ndarray]:
    """Exact task errors per waypoint from FK (the same function for both solvers).

    Returns contact distance along the goal normal [m], in-plane distance [m], tilt of
    the contact z from the normal [rad] and yaw of contact x from the goal x [rad].
    """
    pos, rot = robot.fk_many(angles, offset)
    tgt = make_targets(path, IKParams())
    d = pos - tgt.position
    n, t1, t2 = tgt.rotation[:, :, 2], tgt.rotation[:, :, 0], tgt.rotation[:, :, 1]
    normal = np.abs(np.einsum("ki,ki->k", d, n))
    in_plane = np.hypot(np.einsum("ki,ki->k", d, t1), np.einsum("ki,ki->k", d, t2))
    tilt = np.arccos(np.clip(np.einsum("ki,ki->k", rot[:, :, 2], n), -1.0, 1.0))
    x = rot[:, :, 0]
    yaw = np.abs(np.arctan2(np.einsum("ki,ki->k", x, t2), np.einsum("ki,ki->k", x, t1)))
    return {"contact": normal, "in_plane": in_plane, "tilt": tilt, "yaw": yaw}


def worst_in_contact(err: dict[str, np.ndarray], contact: np.ndarray, uni: bool) -> str:
    c = contact
    parts = [
        f"contact {err['contact'][c].max() * 1e3:.3f} mm",
        f"in-plane {err['in_plane'][c].max() * 1e3:.3f} mm",
        f"tilt {math.degrees(err['tilt'][c].max()):.3f}°",
    ]
    if uni:
        parts.append(f"yaw {math.degrees(err['yaw'][c].max()):.3f}°")
    return ", ".join(parts)


def over_tolerance(err: dict[str, np.ndarray], contact: np.ndarray, uni: bool) -> int:
    """Waypoints whose errors exceed our IK's tolerances (contact or lift ones)."""
    p = IKParams()
    c = contact
    bad = (
        (err["contact"] > np.where(c, p.contact_tolerance, p.lift_tolerance))
        | (err["in_plane"] > np.where(c, p.path_tolerance, p.lift_tolerance))
        | (err["tilt"] > np.where(c, p.tilt_tolerance, p.lift_tilt_tolerance))
    )
    if uni:
        bad |= err["yaw"] > np.where(c, p.yaw_tolerance, p.lift_tilt_tolerance)
    return int(np.count_nonzero(bad))


def pink_collision_model(scene: CollisionScene, model: pin.Model) -> pin.GeometryModel:
    """The scene's objects (its convex hulls, on their joints) and its planning pairs as a
    pinocchio ``GeometryModel`` on ``model`` (pink's, which must have the scene model's
    joints)."""
    if list(model.names) != list(scene.model.names):
        raise ValueError("pink's model and the collision scene's have different joints")
    geom = pin.GeometryModel()
    for i, hull in enumerate(scene.hulls):
        geom.addGeometryObject(
            pin.GeometryObject(
                f"{scene.links[i]}_{i}", int(scene.joint[i]), scene.placement[i], hull
            )
        )
    for k, (a, b) in enumerate(scene.pairs):
        if b < 0:
            raise ValueError("pink's comparison scene has no table (self pairs only)")
        if np.isfinite(scene.required[k]):  # not in contact by default at rest
            geom.addCollisionPair(pin.CollisionPair(int(a), int(b)))
    return geom


class PinkTracker:
    """pink's differential IK tracking a surface path under our limits and tolerances.

    The model is the robot's reduced model with our contact frame, its position limits
    shrunk by the robot's margin. Per goal (waypoint, or an intermediate goal where ours
    splits a long step), pink's QP is solved and integrated until the exact task errors
    are within our tolerances, at most :data:`PINK_MAX_ITERATIONS` times. The joint
    step from the previous accepted configuration is bounded by velocity x dt (the same
    per-waypoint dt as ours) and by our trust region, through a pink ``Limit``.
    ``solver`` is the qpsolvers backend; everything else is pink's defaults, as in its
    examples (``solve_ik(configuration, tasks, dt, solver=...)``, damping 1e-12).

    With ``scene`` (our tracking's :class:`~planner.ik.collision_scene.CollisionScene`),
    pink avoids the same collisions as ours, by its own mechanism: a pinocchio
    ``GeometryModel`` of the scene's convex hulls and planning pairs on pink's
    ``Configuration`` (which measures every pair with ``computeDistances`` at each
    update) and a ``SelfCollisionBarrier`` on the closest ``IKParams.collision_rows``
    pairs, ``d_min`` the scene's self margin. Its rows ``-J dq / dt <= gain (d - d_min)``
    are our velocity damper's ``J dq >= -collision_gain (d - margin)`` with
    ``gain = collision_gain / dt``, set per goal; no safe-displacement cost (ours has none).
    """

    def __init__(
        self, robot: RobotModel, tool, uni: bool, solver: str, scene: CollisionScene | None = None
    ) -> None:
        import pink
        from pink.limits import ConfigurationLimit, Limit

        self.pink = pink
        self.solver = solver
        self.params = p = IKParams()
        self.robot, self.tool, self.uni = robot, tool, uni
        model, self.frame_id = robot.contact_model(tool.offset)
        lower, upper = model.lowerPositionLimit.copy(), model.upperPositionLimit.copy()
        margin = robot.position_margin if p.position_margin is None else p.position_margin
        for j in model.joints[1:]:
            if j.nq == 1 and not robot.continuous[j.idx_v]:
                lower[j.idx_q] = robot.lower[j.idx_v] + margin
                upper[j.idx_q] = robot.upper[j.idx_v] - margin
        model.lowerPositionLimit, model.upperPositionLimit = lower, upper
        self.model, self.data = model, model.createData()
        # Costs normalised by the tolerances, in the contact frame's own axes (pink's
        # frame-task error is a body twist): x, y in-plane, z along the normal.
        yaw_cost = 1.0 / p.yaw_tolerance if uni else 0.0
        self.task = pink.tasks.FrameTask(
            CONTACT_FRAME,
            position_cost=[
                1.0 / p.path_tolerance,
                1.0 / p.path_tolerance,
                1.0 / p.contact_tolerance,
            ],
            orientation_cost=[1.0 / p.tilt_tolerance, 1.0 / p.tilt_tolerance, yaw_cost],
        )
        tracker = self

        class StepLimit(Limit):
            """|q (-) q_prev| <= v_max dt and |dq| <= trust region [rad]."""

            def compute_qp_inequalities(self, configuration, dt):
                bound = np.full(model.nv, p.step_limit)
                lo, hi = -bound, bound
                if tracker.q_prev is not None:
                    moved = pin.difference(model, tracker.q_prev, configuration.q)
                    reach = robot.velocity * tracker.step_dt
                    lo = np.maximum(lo, -reach - moved)
                    hi = np.minimum(hi, reach - moved)
                eye = np.eye(model.nv)
                return np.vstack([eye, -eye]), np.concatenate([hi, -lo])

        self.limits = [ConfigurationLimit(model, config_limit_gain=1.0), StepLimit()]
        self.q_prev: np.ndarray | None = None
        self.step_dt = 1.0
        self.collisions: dict[str, Any] = {}
        self.barriers: list[Any] = []
        if scene is not None:
            from pink.barriers import SelfCollisionBarrier

            geom = pink_collision_model(scene, model)
            self.collisions = {"collision_model": geom, "collision_data": pin.GeometryData(geom)}
            self.barriers = [
                SelfCollisionBarrier(
                    n_collision_pairs=min(p.collision_rows, len(geom.collisionPairs)),
                    gain=p.collision_gain,
                    safe_displacement_gain=0.0,
                    d_min=scene.self_margin,
                )
            ]

    def _errors(self, q, goal_p, goal_r) -> tuple[float, float, float, float]:
        pin.framesForwardKinematics(self.model, self.data, q)
        pose = self.data.oMf[self.frame_id]
        d = pose.translation - goal_p
        n = goal_r[:, 2]
        tilt = math.acos(max(-1.0, min(1.0, float(pose.rotation[:, 2] @ n))))
        x = pose.rotation[:, 0]
        yaw = abs(math.atan2(float(goal_r[:, 1] @ x), float(goal_r[:, 0] @ x))) if self.uni else 0
        return (
            abs(float(n @ d)),
            math.hypot(float(goal_r[:, 0] @ d), float(goal_r[:, 1] @ d)),
            tilt,
            yaw,
        )

    def track(self, path: SurfacePath, theta0: np.ndarray) -> tuple[np.ndarray, int, int]:
        """(angles (N, 7) [rad], QP solves, goals that hit the iteration cap)."""
        pink, p = self.pink, self.params
        tg = make_targets(path, p)
        n = len(tg)
        tol = {
            True: (p.contact_tolerance, p.path_tolerance, p.tilt_tolerance, p.yaw_tolerance),
            False: (
                p.lift_tolerance,
                p.lift_tolerance,
                p.lift_tilt_tolerance,
                p.lift_tilt_tolerance,
            ),
        }
        conf = pink.Configuration(
            self.model, self.data, self.robot.to_config(theta0), **self.collisions
        )
        angles = np.empty((n, self.model.nv))
        theta = np.array(theta0, dtype=float)
        self.q_prev = None
        solves = capped = 0
        for k in range(n):
            ns = int(tg.substeps[k])
            goals = []
            if ns > 1:
                p0, r0 = tg.position[k - 1], tg.rotation[k - 1]
                d_rot = pin.log3(r0.T @ tg.rotation[k])
                for j in range(1, ns):
                    s = j / ns
                    goals.append((p0 + s * (tg.position[k] - p0), r0 @ pin.exp3(s * d_rot), False))
            goals.append((tg.position[k], tg.rotation[k], bool(tg.contact[k])))
            self.step_dt = float(tg.dt[k]) / ns
            for barrier in self.barriers:
                barrier.gain[:] = p.collision_gain / self.step_dt
            for gp, gr, contact in goals:
                self.task.set_target(pin.SE3(gr, gp))
                limit = tol[contact]
                for it in range(PINK_MAX_ITERATIONS + 1):
                    e = self._errors(conf.q, gp, gr)
                    if all(v <= t for v, t in zip(e, limit, strict=True)):
                        break
                    if it == PINK_MAX_ITERATIONS:
                        capped += 1
                        break
                    v = pink.solve_ik(
                        conf,
                        [self.task],
                        self.step_dt,
                        solver=self.solver,
                        limits=self.limits,
                        barriers=self.barriers,
                        safety_break=False,
                    )
                    conf.integrate_inplace(v, self.step_dt)
                    solves += 1
                self.q_prev = conf.q.copy()
            theta = self.robot.to_angles(conf.q, theta)
            angles[k] = theta
        return angles, solves, capped


def our_tracking(
    path, robot, tool, tool_class, theta0, repeat, avoid_collisions: bool = True
) -> tuple[list[float], str]:
    """Seconds of our tracking alone from ``theta0`` (what pink is given), and how measured.

    Uses the tracking loop of :mod:`planner.ik.tracking` directly (a private class: the
    benchmark measures the same work pink does); if its API has changed, falls back to
    ``solve_ik`` minus a 1-waypoint ``solve_ik`` (the seed search).
    ``avoid_collisions=False`` turns our collision avoidance off (``IKParams``).
    """
    params = dataclasses.replace(IKParams(), avoid_collisions=avoid_collisions)
    try:
        from planner.ik.tracking import _Problem

        prob = _Problem(robot, np.asarray(tool.offset, dtype=float), params, tool_class)
        targets = make_targets(path, params)
        times, _ = timed(lambda: prob.track(targets, theta0), repeat)
        return times, "tracking loop"
    except (ImportError, TypeError, AttributeError):
        first = SurfacePath(
            path.position[:1],
            path.orientation[:1],
            path.contact[:1],
            path.stroke[:1],
            path.surface,
            path.tool_class,
        )
        whole, _ = timed(
            lambda: solve_ik(path, robot, tool.offset, params, tool_class=tool_class), repeat
        )
        seed, _ = timed(
            lambda: solve_ik(first, robot, tool.offset, params, tool_class=tool_class), repeat
        )
        return [max(w - s, 1e-9) for w, s in zip(whole, seed, strict=True)], "minus 1-wp solve"


def pink_solvers() -> list[str]:
    """The backends of :data:`PINK_SOLVERS` that qpsolvers has installed, in that order."""
    import qpsolvers

    return [name for name in PINK_SOLVERS if name in qpsolvers.available_solvers]


#: Repeats of pink's runs with collision avoidance (about 10x the time of the others) [-].
PINK_COLLISION_REPEAT = 3


def min_self_distance(scene: CollisionScene, robot: RobotModel, angles: np.ndarray) -> float:
    """The smallest distance between two links' hulls over a joint path, pairs of
    ``scene`` (measured by the scene's exact query, within 5 cm) [m]."""
    return min(scene.query(robot.to_config(a), 0.05).minimum for a in angles)


def bench_pink(report: Report, repeat: int, quick: bool) -> None:
    """Our IK against pink on the same path from the same seed, like for like twice:
    both avoiding the same self-collisions (pink with its ``SelfCollisionBarrier`` on our
    scene's hulls and pairs), and neither avoiding any. The verdicts are on the
    uni-directional path, where both solve the same task; the third ratio (ours with
    collision avoidance against pink without) is info."""
    sec = "3 IK vs pink"
    try:
        import pink  # noqa: F401
    except ImportError as exc:
        report.add(sec, "pink comparison", f"skipped: {exc}")
        return
    robot = get_robot()
    p = IKParams()
    # our tracking's scene without a surface (as in our_tracking): the self pairs only
    scene = CollisionScene(
        robot, None, p.collision_margin, p.collision_tolerance, self_margin=p.self_collision_margin
    )
    n_pairs = int(np.count_nonzero(np.isfinite(scene.required)))
    cases = [("sponge", False)] if quick else [("sweeper", True), ("sponge", False)]
    for tool_name, uni in cases:
        path, tool = standard_path(tool_name)
        if quick:
            path = SurfacePath(
                *(a[:QUICK_PINK_WAYPOINTS] for a in (path.position, path.orientation)),
                path.contact[:QUICK_PINK_WAYPOINTS],
                path.stroke[:QUICK_PINK_WAYPOINTS],
                path.surface,
                path.tool_class,
            )
        n = len(path)
        cls = tool.tool_class
        t_ours, ours = timed(lambda: solve_ik(path, robot, tool.offset, tool_class=cls), repeat)  # noqa: B023
        theta0 = ours.path.angles[0]
        t_track, how = our_tracking(path, robot, tool, cls, theta0, repeat)
        t_free, how_free = our_tracking(
            path, robot, tool, cls, theta0, repeat, avoid_collisions=False
        )
        label = f"{tool_name} ({cls[:4]}., {n} wp)"
        runs: dict[bool, dict[str, tuple]] = {False: {}, True: {}}  # collisions -> backend -> run
        for collide in (False, True):
            for solver in pink_solvers():
                tracker = PinkTracker(robot, tool, uni, solver, scene if collide else None)
                rep = min(repeat, PINK_COLLISION_REPEAT) if collide else repeat
                what = (
                    f"+ {solver} + SelfCollisionBarrier ({n_pairs} pairs)"
                    if collide
                    else f"+ {solver}"
                )
                # silence the warnings pink prints at the limits (safety_break=False)
                try:
                    with contextlib.redirect_stdout(io.StringIO()), warnings.catch_warnings():
                        # qpsolvers warns that it converts pink's dense matrices for OSQP
                        warnings.simplefilter("ignore")
                        t_run, result = timed(lambda: tracker.track(path, theta0), rep)  # noqa: B023
                except Exception as exc:  # a backend pink cannot use here: say so, go on
                    report.add(sec, f"{label}: pink {what}", f"failed: {exc}"[:200])
                    continue
                runs[collide][solver] = (t_run, *result)
                e_run = task_errors(robot, tool.offset, result[0], path)
                extra = ""
                if collide:
                    extra = f"; links >= {min_self_distance(scene, robot, result[0]) * 1e3:.1f} mm"
                report.add(
                    sec,
                    f"{label}: pink {metadata.version('pin-pink')} {what}, from our seed",
                    f"{med(t_run) / n * 1e6:.0f} µs/wp ({result[1] / n:.2f} QPs/wp)",
                    f"{min(t_run) / n * 1e6:.0f} µs/wp",
                    ratio=f"{over_tolerance(e_run, path.contact, uni)} wp over tol.; "
                    f"{result[2]} goals capped{extra}",
                )
        if not runs[False] or not runs[True]:
            report.add(sec, f"{label}: pink", "no qpsolvers backend ran", status="FAIL")
            continue
        best = {c: min(runs[c], key=lambda k: med(runs[c][k][0])) for c in runs}  # noqa: B023
        t_pink = {c: runs[c][best[c]][0] for c in runs}
        iters = float(np.sum(ours.iterations)) / n
        report.add(
            sec,
            f"{label}: ours, solve_ik incl. seed",
            f"{med(t_ours) / n * 1e6:.0f} µs/wp (branch {ours.branch} of {ours.branches})",
            f"{min(t_ours) / n * 1e6:.0f} µs/wp",
        )
        report.add(
            sec,
            f"{label}: ours, tracking from the seed ({how})",
            f"{med(t_track) / n * 1e6:.0f} µs/wp ({iters:.2f} QPs/wp)",
            f"{min(t_track) / n * 1e6:.0f} µs/wp",
            ratio=f"links >= {min_self_distance(scene, robot, ours.path.angles) * 1e3:.1f} mm",
        )
        report.add(
            sec,
            f"{label}: ours, tracking from the seed without collision avoidance ({how_free})",
            f"{med(t_free) / n * 1e6:.0f} µs/wp",
            f"{min(t_free) / n * 1e6:.0f} µs/wp",
        )
        # --quick's prefix is too short for a verdict
        primary = uni and not quick
        target = f">= {TARGET_IK_SPEEDUP:.0f}x (aim {AIM_IK_SPEEDUP:.0f}x)"
        for name, t_p, t_o, is_primary in (
            (
                f"both avoiding the self-collisions ({best[True]} + barrier)",
                t_pink[True],
                t_track,
                primary,
            ),
            (f"neither avoiding collisions ({best[False]})", t_pink[False], t_free, primary),
            (f"ours avoiding collisions, pink not ({best[False]})", t_pink[False], t_track, False),
        ):
            like = med(t_p) / med(t_o)
            report.add(
                sec,
                f"{label}: speed-up pink at its best / ours, tracking from the same seed, {name}",
                f"{like:.1f}x",
                f"{min(t_p) / min(t_o):.1f}x (of mins)",
                target,
                f"{like / TARGET_IK_SPEEDUP:.2f} of target",
                verdict(like >= TARGET_IK_SPEEDUP) if is_primary else "info",
            )
        seed_time = fmt_s(med(t_ours) - med(t_track))
        for name, t_p, is_primary in (
            (f"pink avoiding the self-collisions ({best[True]} + barrier)", t_pink[True], primary),
            (f"pink not avoiding collisions ({best[False]})", t_pink[False], False),
        ):
            speedup = med(t_p) / med(t_ours)
            report.add(
                sec,
                f"{label}: speed-up pink at its best / ours incl. its seed search, {name}",
                f"{speedup:.1f}x",
                f"{min(t_p) / min(t_ours):.1f}x (of mins)",
                f">= {TARGET_IK_SEED_SPEEDUP:g}x",
                f"{speedup / TARGET_IK_SEED_SPEEDUP:.2f} of target; seed {seed_time}",
                verdict(speedup >= TARGET_IK_SEED_SPEEDUP) if is_primary else "info",
            )
        tolerances = "0.5 mm, 1 mm, 1°" + (", 2°" if uni else "")
        checked = [("ours", ours.path.angles, "")]
        for collide in (False, True):
            _, angles, _, capped = runs[collide][best[collide]]
            what = f"pink + {best[collide]}" + (" + barrier" if collide else "")
            checked.append((what, angles, f"; {capped} goals capped"))
        for what, angles, extra in checked:
            errors = task_errors(robot, tool.offset, angles, path)
            bad = over_tolerance(errors, path.contact, uni)
            report.add(
                sec,
                f"{label}: {what}, max errors in contact",
                worst_in_contact(errors, path.contact, uni),
                target=tolerances,
                ratio=f"{bad} wp over tol.{extra}",
                status=verdict(bad == 0),
            )


# ----------------------------------------------------------------- 4: durations
def bench_durations(report: Report, plans: dict[str, Any], quick: bool) -> None:
    """Durations of the default (jerk-limited) plans and of ``timing.stroke_jerk=false``.

    The target rows are the default plans of :data:`DURATION_TARGET_TOOLS`; the
    scrubber and the non-jerk option are measured (info). Each plan's optimum is TOPP-RA's
    duration under the velocity, acceleration and cleaning-speed limits only.
    """
    sec = "4 durations"
    tools = ("sponge",) if quick else ("sponge", "sweeper", "scrubber")
    fast = TimingParams(stroke_jerk=False)
    cases: list[tuple[str, Any, bool]] = []
    for tool in tools:
        pattern = sample_pattern(tool)
        plan = plans.get(tool) or plan_pattern(pattern, STANDARD_SURFACE, PlanOptions(tool=tool))
        cases.append((tool, plan, tool in DURATION_TARGET_TOOLS))
        old = plan_pattern(pattern, STANDARD_SURFACE, PlanOptions(tool=tool, timing=fast))
        cases.append((f"{tool}, timing.stroke_jerk=false", old, False))
    if "sponge" in plans:
        smooth = PlanOptions(smoothing=SmoothingParams())
        smoothed = plan_pattern(sample_pattern("sponge"), STANDARD_SURFACE, smooth)
        tracked = plans["sponge"].timing_report["stroke_time"]
        report.add(
            sec,
            "sponge, smoothed joint path (plan --smooth): strokes executed, smoothed / tracked",
            f"{smoothed.timing_report['stroke_time']:.2f} s / {tracked:.2f} s",
            ratio=f"{smoothed.timing_report['stroke_time'] / tracked:.3f}x; "
            f"NLP {smoothed.stage_seconds['smoothing']:.2f} s",
        )
        cases.append(("sponge, smoothed (plan --smooth)", smoothed, False))
    for name, plan, target in cases:
        r = plan.timing_report
        optimum = sum(s["optimum"] for s in r["strokes"])
        lower = sum(s["lower_bound"] for s in r["strokes"])
        best = optimum + r["transition_time"]
        ratio = r["duration"] / best
        report.add(
            sec,
            f"{name}: executed / (TOPP-RA optimum without jerk + lifts)",
            f"{r['duration']:.2f} s / {best:.2f} s",
            target=f"<= {TARGET_DURATION_RATIO}x" if target else "",
            ratio=f"{ratio:.3f}x",
            status=verdict(ratio <= TARGET_DURATION_RATIO) if target else "info",
        )
        jerk_ratio = r["proof"]["stroke_jerk_ratio"]
        claimed = bool(r.get("jerk_limited"))
        jerk_ok = jerk_ratio <= 1.0 + r["proof"]["limit_tolerance"]
        # the default plans of the target tools must be jerk-limited (claimed) and within
        # the limit; other plans are judged on their claim, or measured
        judged = target or claimed
        report.add(
            sec,
            f"{name}: worst stroke jerk / jerk limit (1 kHz proof)",
            f"{jerk_ratio:.2f}x",
            target=f"<= {1.0 + r['proof']['limit_tolerance']:g}x, jerk-limited" if judged else "",
            ratio=f"report.timings.jerk_limited: {str(claimed).lower()}",
            status=verdict(jerk_ok and claimed) if judged else "info",
        )
        report.add(
            sec,
            f"{name}: strokes executed / TOPP-RA optimum without jerk",
            f"{r['stroke_time']:.2f} s / {optimum:.2f} s",
            ratio=f"{r['stroke_time'] / optimum:.3f}x",
        )
        capped = sum(s.get("capped_optimum", s["optimum"]) for s in r["strokes"])
        ramps = sum(s["ramp"] for s in r["strokes"])
        pieces = sum(s["pieces"] for s in r["strokes"])
        scale = min(s["time_scale"] for s in r["strokes"])
        report.add(
            sec,
            f"{name}: strokes: optimum with the jerk speed cap, box-filter ramps ({pieces} pieces)",
            f"{capped:.2f} s, {ramps:.2f} s",
            ratio=f"{capped / optimum:.3f}x the optimum; min re-time scale {scale:.3f}",
        )
        report.add(
            sec,
            f"{name}: contact time / lower bound (length / cleaning speed)",
            f"{r['contact_time']:.2f} s / {lower:.2f} s",
            ratio=f"{r['contact_time'] / lower:.2f}x",
        )


# ------------------------------------------------------------------- 6: check
#: A UR5 problem of the check benchmark: the sponge sample on a surface of the UR5's work
#: area (it stands on the table it cleans).
UR5_SURFACE = Surface(size=(0.30, 0.40), origin=(0.30, -0.10, 0.0), yaw=0.0)


def check_cases(quick: bool) -> list[tuple[str, PlanOptions, Surface]]:
    """(label, options, surface) of the plans whose check is timed against their planning."""
    cases = [("sponge standard, pr2", PlanOptions(), STANDARD_SURFACE)]
    if not quick:
        dense = PlanOptions(tiling=TilingParams(resample_step=DENSE_STEP))
        cases += [
            (f"sponge dense ({DENSE_STEP * 1e3:.1f} mm step), pr2", dense, STANDARD_SURFACE),
            ("sponge 0.30 x 0.40 m, ur5", PlanOptions(robot="ur5"), UR5_SURFACE),
        ]
    return cases


def bench_check(report: Report, repeat: int, quick: bool) -> None:
    """``cleanplan check`` of a plan file against planning it, in turns.

    Each repeat plans the problem (``plan_pattern``, timed), writes the plan file (not
    timed) and checks the file (``check_plan`` on its path: reading and parsing the JSON
    included, as the CLI does; timed). Both run warm, as in a batch process: the robot
    model and the check's URDF, meshes and SRDF pairs are loaded once before the clock.
    The verdict is the ratio of the medians (info with --quick's single repeat).
    """
    from planner.check import check_plan
    from planner.pipeline import write_plan

    sec = "6 check"
    pattern = sample_pattern("sponge")
    for label, options, surface in check_cases(quick):
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "plan.json"
            write_plan(plan_pattern(pattern, surface, options), path)  # warm both
            check_plan(path)
            t_plan, t_check, passed = [], [], True
            samples = 0
            for _ in range(repeat):
                t0 = time.perf_counter()
                plan = plan_pattern(pattern, surface, options)
                t_plan.append(time.perf_counter() - t0)
                write_plan(plan, path)
                samples = len(plan.trajectory.time)
                t0 = time.perf_counter()
                result = check_plan(path)
                t_check.append(time.perf_counter() - t0)
                passed = passed and result.passed
        ratio = med(t_check) / med(t_plan)
        report.add(
            sec,
            f"{label}: cleanplan check / planning ({samples} samples, check "
            f"{'passed' if passed else 'FAILED'})",
            f"{fmt_s(med(t_check))} / {fmt_s(med(t_plan))}",
            f"{fmt_s(min(t_check))} / {fmt_s(min(t_plan))}",
            f"<= {TARGET_CHECK_RATIO:.2f}x",
            f"{ratio:.2f}x",
            verdict(ratio <= TARGET_CHECK_RATIO and passed) if not quick else "info",
        )


# ------------------------------------------------------------- 5: batch and reach
#: Jobs of the batch benchmark (the issue's "40 standard jobs").
BATCH_JOBS = 40
#: The reach-map benchmark's surface: 2 m x 1 m in front of the base (the issue's table).
REACH_SURFACE = Surface(size=(2.0, 1.0), origin=(0.36, -1.0, 0.72), yaw=0.0)
#: The base-planning benchmark's tables (those of the reach issue), placed in the world
#: away from the base: base planning chooses the base poses itself. Timed once each.
BASES_SURFACES = (
    Surface(size=(1.2, 0.8), origin=(1.0, -0.4, 0.72), yaw=0.0),
    Surface(size=(2.0, 1.0), origin=(1.0, -0.4, 0.72), yaw=0.0),
)
#: Grid of the reach map [m] (2 cm: 100 x 50 = 5000 points).
REACH_RESOLUTION = 0.02


def _batch_jobs(folder: Path) -> list[dict[str, Any]]:
    """The standard job ``BATCH_JOBS`` times: sponge sample -> standard surface."""
    samples = files("extraction.samples")
    surface = folder / "standard.yaml"
    s = STANDARD_SURFACE
    surface.write_text(
        f"size: [{s.size[0]}, {s.size[1]}]\norigin: [{', '.join(str(v) for v in s.origin)}]\n"
        f"yaw: {s.yaw}\n"
    )
    return [
        {
            "id": f"job{k:02d}",
            "demo": str(samples / "sponge.csv"),
            "training_surface": str(samples / "training.yaml"),
            "surfaces": [str(surface)],
            "tool": "sponge",
        }
        for k in range(BATCH_JOBS)
    ]


#: Environment of the benchmark's Dask workers: Dask's own defaults without
#: MALLOC_TRIM_THRESHOLD_ (see the README's "Batches on a Dask cluster").
DASK_WORKER_ENVIRON = {"OMP_NUM_THREADS": 1, "MKL_NUM_THREADS": 1, "OPENBLAS_NUM_THREADS": 1}
#: Dask configuration of the benchmark's cluster, the README's worker command's
#: (DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED=False): the worker's profiler samples the
#: running job every 10 ms on the event-loop thread, 4-6 % of a job's CPU time here.
DASK_CONFIG = {
    "distributed.nanny.pre-spawn-environ": DASK_WORKER_ENVIRON,
    "distributed.worker.profile.enabled": False,
}


def _warm_worker() -> None:
    """Import the planner and load the robot model in a Dask worker process."""
    from planner.pipeline import warm_up

    warm_up()


def bench_batch(report: Report) -> None:
    sec = "5 batch"
    try:
        from planner import batch
    except ImportError as exc:
        report.add(sec, "batch scaling", f"skipped: {exc}")
        return
    if not callable(getattr(batch, "run", None)):
        report.add(sec, "batch scaling", "skipped: planner.batch.run is absent")
        return
    walls: dict[str, float] = {}
    rows: dict[str, list] = {}
    stage_times: dict[str, float] = {}
    load_before = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp:
        jobs = _batch_jobs(Path(tmp))

        def once(key: str, **kwargs: Any) -> None:
            out = Path(tmp) / key
            t0 = time.perf_counter()
            res = batch.run(jobs, out, progress=False, **kwargs)
            walls[key] = time.perf_counter() - t0
            rows[key] = res.rows
            if key == "local1":
                for job_json in sorted(out.glob("*/job.json")):
                    for name, value in json.loads(job_json.read_text()).get("timings", {}).items():
                        if isinstance(value, int | float):
                            stage_times[name] = stage_times.get(name, 0.0) + float(value)
            bad = [r for r in res.rows if r.failed]
            if bad:
                raise RuntimeError(f"{key}: {len(bad)} jobs failed, e.g. {bad[0].error}")

        once("local1", executor="local", workers=1)
        once("local2", executor="local", workers=2)
        local2_first = walls["local2"]  # the scaling pair: one run each, back to back
        try:
            import dask
            import distributed

            # Dask's nannies set MALLOC_TRIM_THRESHOLD_=65536 in their workers, which
            # slowed planning ~45 % here (glibc then trims on every free); the README's
            # worker command drops it, and so does this cluster (BLAS stays at 1 thread,
            # as in the local pool's workers), and turns the workers' profiler off.
            dask.config.set(DASK_CONFIG)
            with contextlib.redirect_stderr(io.StringIO()):
                cluster = distributed.LocalCluster(
                    n_workers=2,
                    processes=True,
                    threads_per_worker=1,
                    host="127.0.0.1",
                    dashboard_address=None,
                )
                client = distributed.Client(cluster)
            # Throughput is a steady-state figure: let each worker import cleanplan and
            # load the robot model before the clock starts, as the forked local pool
            # inherits both from this process.
            client.run(_warm_worker)
            try:
                # alternate the two executors and keep each one's faster run: on a shared
                # machine a single pair of runs mostly measures who ran in a quieter minute
                once("dask2", scheduler=client)
                once("local2b", executor="local", workers=2)
                once("dask2b", scheduler=client)
                walls["local2"] = min(walls["local2"], walls.pop("local2b"))
                walls["dask2"] = min(walls["dask2"], walls.pop("dask2b"))
            finally:
                with contextlib.redirect_stderr(io.StringIO()):
                    client.close()
                    cluster.close()
        except Exception as exc:  # no Dask, or its cluster would not start: say so
            walls["dask2"] = math.nan
            report.add(sec, "Dask LocalCluster vs local pool", f"skipped: {exc}"[:200])
    load_after = os.getloadavg()[0]
    report.note(
        f"batch: 1-minute load average {load_before:.1f} before and {load_after:.1f} after "
        f"the batch runs on {os.cpu_count()} cores; with other work running, 2 workers "
        "cannot get 2 free cores, so the scaling and Dask rows measure the contention too."
    )
    scaling = local2_first / walls["local1"]
    report.add(
        sec,
        f"{BATCH_JOBS} standard jobs: 1 worker -> 2 workers (local pool)",
        f"{walls['local1']:.1f} s -> {local2_first:.1f} s",
        target=f"< {TARGET_BATCH_SCALING}",
        ratio=f"{scaling:.2f}",
        status=verdict(scaling < TARGET_BATCH_SCALING),
    )
    one = rows["local1"]
    # A job's work is its stages (extract, synthesize, plan, check: what a user calling the
    # library would run too); the batch's overhead is everything else: hashing, the
    # temporary folder and its rename, manifests, fsync, summary rewrites, pool IPC.
    stage_time = sum(stage_times.values())
    job_walls = sum(r.wall_time_s or 0.0 for r in one)
    machinery = (walls["local1"] - stage_time) / stage_time
    planning = sum(r.planning_time_s or 0.0 for r in one)
    report.add(
        sec,
        "batch overhead / job work (1 worker; batch wall - sum of stage times)",
        f"{machinery:.1%}",
        target=f"< {TARGET_BATCH_OVERHEAD:.0%}",
        ratio=f"batch {walls['local1']:.1f} s, stages {stage_time:.1f} s "
        f"(plan {stage_times.get('plan', 0.0):.1f}, check {stage_times.get('check', 0.0):.1f}, "
        f"extract {stage_times.get('extract', 0.0):.1f}, synthesize {stage_times.get('synthesize', 0.0):.1f})",
        status=verdict(machinery < TARGET_BATCH_OVERHEAD),
    )
    report.add(
        sec,
        "share of a job outside the planning stage (extraction, check, files)",
        f"{(job_walls - planning) / planning:.1%} of planning time",
        ratio=f"jobs {job_walls:.1f} s, planning {planning:.1f} s",
    )
    if math.isfinite(walls["dask2"]):
        gap = walls["dask2"] / walls["local2"] - 1.0
        report.add(
            sec,
            "Dask LocalCluster (2 workers) vs local pool (2 workers)",
            f"{walls['dask2']:.1f} s vs {walls['local2']:.1f} s (faster of two runs each)",
            target=f"within {TARGET_DASK_GAP:.0%}",
            ratio=f"{gap:+.1%}",
            status=verdict(abs(gap) <= TARGET_DASK_GAP),
        )


def bench_reach(report: Report, repeat: int) -> None:
    sec = "5 reach"
    try:
        from planner.reach import ReachParams, plan_bases, reach_map
    except ImportError as exc:
        report.add(sec, "reach maps", f"skipped: {exc}")
        return
    from planner.tools import get_tool

    robot, sponge = get_robot(), get_tool("sponge")
    params = ReachParams(resolution=REACH_RESOLUTION)
    times, rmap = timed(lambda: reach_map(robot, sponge, REACH_SURFACE, params), repeat)
    report.add(
        sec,
        f"reach map 2 m x 1 m at 2 cm ({len(rmap.points)} points, {rmap.fraction:.0%} reachable)",
        fmt_s(med(times)),
        fmt_s(min(times)),
        f"< {fmt_s(TARGET_REACH_MAP)}",
        f"{med(times) / TARGET_REACH_MAP:.2f} of budget",
        verdict(med(times) < TARGET_REACH_MAP),
    )
    # the first call also samples the wrist sphere (cached per robot object) and builds
    # the collision model; the median above is of warm calls
    report.add(sec, "reach map 2 m x 1 m at 2 cm, first call in the process", fmt_s(times[0]))
    for surface in BASES_SURFACES:
        t0 = time.perf_counter()
        plan = plan_bases(surface, sponge)
        seconds = time.perf_counter() - t0
        L, W = surface.size
        report.add(
            sec,
            f"base planning {L:g} m x {W:g} m ({len(plan.poses)} poses, lower bound "
            f"{plan.lower_bound}, covered {plan.covered_fraction:.0%})",
            fmt_s(seconds),
            target=f"< {fmt_s(TARGET_BASE_PLANNING)}",
            ratio=f"{seconds / TARGET_BASE_PLANNING:.2f} of budget",
            status=verdict(seconds < TARGET_BASE_PLANNING),
        )


#: The agreement measurement of issue 4: random surfaces, grid, allowed false rate.
AGREEMENT_SURFACES = 20
AGREEMENT_RESOLUTION = 0.04
AGREEMENT_MAX_FALSE = 0.01


def bench_agreement(report: Report) -> None:
    """Reach map vs the planner's IK and a 32-start IK (scripts/reach_agreement.py)."""
    from planner.reach import ReachParams
    from planner.reach.agreement import REFERENCE_SEEDS, measure_agreement
    from planner.reach.surfaces import random_surfaces
    from planner.tools import get_tool

    sec = "5 reach"
    surfaces = random_surfaces(AGREEMENT_SURFACES, rng_seed=0)
    rep = measure_agreement(
        get_robot(),
        get_tool("sponge"),
        surfaces,
        ReachParams(resolution=AGREEMENT_RESOLUTION),
        seeds=REFERENCE_SEEDS,
        rng_seed=0,
    )
    label = f"{AGREEMENT_SURFACES} random surfaces at {AGREEMENT_RESOLUTION * 100:g} cm"
    report.add(
        sec,
        f"agreement, {label}: map-reachable points the planner's IK fails",
        f"{rep.ik_failed} of {rep.reachable}",
        target="0",
        status=verdict(rep.ik_failed == 0),
    )
    rate = rep.false_rate_unreachable
    report.add(
        sec,
        f"agreement, {label}: false unreachable vs a {REFERENCE_SEEDS}-start IK",
        f"{rep.false_unreachable} of {rep.unreachable} unreachable verdicts "
        f"({rep.proved_far} proved far); {rep.points} points",
        target=f"<= {AGREEMENT_MAX_FALSE:.0%}",
        ratio=f"{rate:.3%} of verdicts, {rep.false_rate_points:.3%} of points",
        status=verdict(rate <= AGREEMENT_MAX_FALSE),
    )
    report.add(sec, f"agreement, {label}: measurement time", fmt_s(rep.seconds))


# ---------------------------------------------------------------------------- main
#: Sections ``--only`` can select (``planning`` is the standard sponge plan; ``dense`` and
#: ``sweeper`` its dense and sweeper variants; ``durations`` plans what it needs).
SECTIONS = (
    "extraction",
    "planning",
    "dense",
    "sweeper",
    "pink",
    "durations",
    "check",
    "reach",
    "agreement",
    "batch",
)


def run(args: argparse.Namespace) -> Report:
    report = Report()
    repeat = 1 if args.quick else args.repeat
    only = set(args.only or SECTIONS)

    def guarded(name: str, fn: Callable[[], Any]) -> Any:
        try:
            return fn()
        except Exception as exc:  # a broken section must not hide the others
            traceback.print_exc(file=sys.stderr)
            report.add(name, "error", f"{type(exc).__name__}: {exc}"[:200], status="FAIL")
            return None

    if "extraction" in only:
        guarded("1 extraction", lambda: bench_extraction(report, repeat))
    plans: dict[str, Any] = {}

    def planning() -> None:
        sponge = sample_pattern("sponge")
        if only & {"planning", "durations"}:
            plans["sponge"] = bench_plan(
                report, repeat, sponge, "sponge standard", PlanOptions(), None
            )
        if not args.quick and "dense" in only:
            dense = PlanOptions(tiling=TilingParams(resample_step=DENSE_STEP))
            bench_plan(
                report,
                repeat,
                sponge,
                f"sponge dense ({DENSE_STEP * 1e3:.1f} mm step)",
                dense,
                TARGET_DENSE_PLAN,
            )
        if not args.quick and only & {"sweeper", "durations"}:
            sweeper = sample_pattern("sweeper")
            plans["sweeper"] = bench_plan(
                report, repeat, sweeper, "sweeper standard", PlanOptions(tool="sweeper"), None
            )

    if only & {"planning", "dense", "sweeper", "durations"}:
        guarded("2 planning", planning)
    if "pink" in only:
        guarded("3 IK vs pink", lambda: bench_pink(report, repeat, args.quick))
    if "durations" in only:
        guarded("4 durations", lambda: bench_durations(report, plans, args.quick))
    if "check" in only:
        guarded("6 check", lambda: bench_check(report, repeat, args.quick))
    if not args.quick:
        if "reach" in only:
            guarded("5 reach", lambda: bench_reach(report, repeat))
        if "agreement" in only:
            guarded("5 reach", lambda: bench_agreement(report))
        if "batch" in only:
            guarded("5 batch", lambda: bench_batch(report))
    return report


def table(report: Report) -> str:
    head = "| # | benchmark | measured (median) | min | target | ratio | result |"
    lines = [head, "|---|---|---|---|---|---|---|"]
    for r in report.rows:
        lines.append(
            f"| {r.section} | {r.name} | {r.value} | {r.minimum} | {r.target} | {r.ratio} "
            f"| {r.status} |"
        )
    return "\n".join(lines)


def markdown(report: Report, command: str, info: dict[str, str], seconds: float) -> str:
    date = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC")
    passed = sum(r.status == "PASS" for r in report.rows)
    failed = sum(r.status == "FAIL" for r in report.rows)
    out = [
        "# Benchmarks",
        "",
        "Generated by `scripts/bench.py`; do not edit by hand (rerun with `--write`).",
        "",
        f"- date: {date}",
        f"- command: `{command}`",
        f"- run time: {seconds:.0f} s",
        f"- targets: {passed} PASS, {failed} FAIL",
        "",
        "## Machine",
        "",
        *(f"- {k}: {v}" for k, v in info.items()),
        "",
        "## Method",
        "",
        "Every timing is repeated (`--repeat`) in one process; the table gives the median and",
        "the min. Comparisons are ratios of two measurements in the same run on the same input.",
        "The machine is shared (2 cores, other jobs running): absolute times vary from run to",
        "run, ratios much less. Inputs are deterministic (fixed seeds, bundled samples).",
        "",
        "## Results",
        "",
        table(report),
        "",
    ]
    if report.notes:
        out += ["## Notes", "", *(f"- {n}" for n in report.notes), ""]
    return "\n".join(out)


def write_atomic(path: Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    ap.add_argument("--quick", action="store_true", help="a small subset (smoke test)")
    ap.add_argument("--repeat", type=int, default=5, help="repeats per timing (default 5)")
    ap.add_argument("--write", action="store_true", help=f"also write {REPORT.name}")
    ap.add_argument(
        "--only",
        action="append",
        choices=SECTIONS,
        help="run only this section (repeatable; default all)",
    )
    args = ap.parse_args(argv)
    if args.only and args.write:
        ap.error("--write needs every section (no --only)")
    if args.repeat < 1:
        ap.error("--repeat must be >= 1")
    t0 = time.perf_counter()
    info = machine()
    # every row on one BLAS thread, as cleanplan plans (planner.threads), pink included:
    # its small QPs gain nothing from a second thread either, and lose on a busy machine
    with one_blas_thread():
        report = run(args)
    seconds = time.perf_counter() - t0
    print(table(report))
    for n in report.notes:
        print(f"note: {n}")
    if args.write:
        command = "python scripts/bench.py " + " ".join(argv if argv is not None else sys.argv[1:])
        write_atomic(REPORT, markdown(report, command.strip(), info, seconds))
        print(f"wrote {REPORT}", file=sys.stderr)
    failed = [r for r in report.rows if r.status == "FAIL"]
    for r in failed:
        print(f"FAIL: {r.section}: {r.name}: {r.value}", file=sys.stderr)
    # exit 1 when a target is missed (the table and the report are written first)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
