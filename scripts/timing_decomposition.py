#!/usr/bin/env python3
"""Where the jerk-limited strokes' time goes: a per-stroke, per-cause decomposition.

Usage::

    python scripts/timing_decomposition.py [--tool sponge] [--per-piece] [--lp]
                                           [-t key=value ...]

Plans the bench's standard problem of ``--tool`` (the sample pattern on the 0.35 x 0.30 m
surface, default options), keeps the timing stage's inputs, and times every stroke piece
again as :func:`planner.timing.time_stroke` does (same cuts, same parameters, plus the
``-t`` overrides of :class:`~planner.timing.TimingParams`). Each piece's executed duration
is split into::

    executed = optimum    TOPP-RA without any jerk consideration
             + cap        the geometric jerk speed cap (capped_optimum - optimum)
             + resolve    local acceleration re-solves (last solve - capped_optimum)
             + ramp       the box-filter window, widenings included
             + warp       local clock slow-downs
             + uniform    uniform slow-downs and the rounding to dt

and summed per stroke.

``--lp`` adds, per stroke, two estimates of the jerk-limited optimum on the same grid and
spline, from a sequential LP on ``x = sd^2`` (:func:`jerk_lp`): with the joint jerk
``sd (q3 x + 1.5 q2 x' + 0.5 q1 x'')`` (x', x'' finite differences on the grid) held within
the limit at the grid points ("signed": the terms may cancel there, which the executed
motion between grid points does not honour, so it is optimistic), and with
``|q3| x + |1.5 q2 x' + 0.5 q1 x''|`` held within it ("split": conservative). Neither
includes the rest-to-rest ramps (about ``max(a / J)`` per piece). Nothing here is a
target; scripts/bench.py holds those.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

import numpy as np
import scipy.sparse as sparse
import toppra
from scipy.optimize import linprog

sys.path.insert(0, str(Path(__file__).resolve().parent))

import bench  # noqa: E402  (the standard problem and sample patterns)
import planner.pipeline as pipeline  # noqa: E402
from planner.pipeline import PlanOptions, plan_pattern  # noqa: E402
from planner.timing import TimingParams  # noqa: E402
from planner.timing import strokes as st  # noqa: E402
from planner.timing.geometry import derivatives  # noqa: E402
from planner.timing.inputs import planning_limits  # noqa: E402

CAUSES = ("optimum", "cap", "resolve", "ramp", "warp", "uniform")

LP_ITERATIONS = 6
"""Sequential LP iterations; the last allows no increase of x (its jerk rows, linearised
at the previous iterate, are then conservative in sqrt(x))."""

LP_TRUST = 0.5
"""Trust region of the earlier iterations: x may grow by this fraction [-]."""

LP_FLOOR = 1e-6
"""Floor on the linearisation point x [1/s^2] (the rows scale with 1 / sqrt(x))."""


def capture(tool: str):
    """Plan the standard problem; return the timing stage's inputs and the plan's report."""
    seen = {}
    original = pipeline.time_plan

    def spy(strokes, transitions, rest, limits, v_max, params=None, **kwargs):
        seen["inputs"] = (list(strokes), limits, float(v_max), params)
        return original(strokes, transitions, rest, limits, v_max, params, **kwargs)

    pipeline.time_plan = spy
    try:
        problem = bench.sample_pattern(tool)
        plan = plan_pattern(problem, bench.STANDARD_SURFACE, PlanOptions(tool=tool))
    finally:
        pipeline.time_plan = original
    return seen["inputs"], plan.timing_report


def pieces_of(stroke, params: TimingParams):
    """The rest-to-rest pieces of a stroke as time_stroke cuts it: (q, sigma, contact)."""
    keep = st.distinct_waypoints(stroke.angles, params.duplicate_tol)
    both = stroke.contact[:-1] & stroke.contact[1:]
    sigma = np.concatenate([[0.0], np.cumsum(np.where(both, np.diff(stroke.arc_length), 0.0))])
    q, sigma, contact = stroke.angles[keep], sigma[keep], stroke.contact[keep]
    corners = st.corner_indices(q, params.corner_angle, params.reversal_fraction, params.cusp_angle)
    bounds = [0, *corners.tolist(), len(q) - 1]
    return [
        (q[a : b + 1], sigma[a : b + 1], contact[a : b + 1])
        for a, b in zip(bounds[:-1], bounds[1:], strict=True)
    ]


def split(info) -> dict[str, float]:
    """One piece's executed duration by cause (see the module docstring) [s]."""
    warped = info["time_scale"] * info["executed"]
    solved = warped - info["warp"] - info["ramp"]
    return {
        "optimum": info["optimum"],
        "cap": info["capped_optimum"] - info["optimum"],
        "resolve": solved - info["capped_optimum"],
        "ramp": info["ramp"],
        "warp": info["warp"],
        "uniform": info["executed"] - warped,
    }


def _band(centre: np.ndarray, coeffs, rows: int, cols: int) -> sparse.csr_matrix:
    """Rows r with coefficients (c_{-1}, c_0, c_{+1}) on columns centre - 1 .. centre + 1."""
    r = np.arange(rows)
    data = np.concatenate(coeffs)
    ri = np.concatenate([r, r, r])
    ci = np.concatenate([centre - 1, centre, centre + 1])
    return sparse.csr_matrix((data, (ri, ci)), shape=(rows, cols))


def jerk_lp(q, sigma, limits, v_max: float, params: TimingParams, signed: bool) -> float:
    """Duration [s] of a jerk-limited path-velocity profile of one piece, from rest to rest,
    by sequential LP on x = sd^2 at toppra's grid (see the module docstring).

    Rows: the velocity limits (and the cleaning-speed cap on sigma) as bounds on x; the
    joint accelerations ``q2 x + q1 x' / 2`` at both ends of each grid interval; the joint
    jerks at the interior grid points, divided by ``sqrt(x_prev)``. The objective is the
    duration linearised at the previous iterate; it starts from TOPP-RA's solution
    without jerk. ``q3`` at a knot is the larger of the two cubic pieces' (it jumps).
    """
    n = limits.dof
    du = np.linalg.norm(np.diff(q, axis=0), axis=1)
    u = np.concatenate([[0.0], np.cumsum(du)])
    grid = st.path_grid(u, int(params.grid_subdivisions), params.grid_step)
    path = toppra.SplineInterpolator(u, np.column_stack([q, sigma]))
    vel, acc = planning_limits(limits, params)
    vmax_full = np.append(vel, v_max / (1.0 + params.limit_tolerance))
    alim = np.append(acc, params.arc_acceleration_bound)
    _, data = st._solve(path, grid, vmax_full, alim, -1, 0)
    s = np.asarray(data.gridpoints)
    g = s.size
    x = np.maximum(np.asarray(data.sd_vec, dtype=float), 0.0) ** 2
    _, p1, p2, p3 = derivatives(path.cspl, s)
    with np.errstate(divide="ignore"):
        xv = np.min((vmax_full[None, :] / np.abs(p1[:, : n + 1])) ** 2, axis=1)
    h = np.diff(s)
    first = np.arange(g - 1)
    blocks, rhs = [], []
    for end in (0, 1):  # the acceleration at both ends of interval i
        k = first + end
        for j in range(n):
            lo = p2[k, j] * (1 - end) - p1[k, j] / (2 * h)
            hi = p2[k, j] * end + p1[k, j] / (2 * h)
            a = sparse.csr_matrix(
                (np.r_[lo, hi], (np.r_[first, first], np.r_[first, first + 1])), shape=(g - 1, g)
            )
            blocks += [a, -a]
            rhs += [np.full(g - 1, acc[j])] * 2
    m = np.arange(1, g - 1)
    hl, hr = h[:-1], h[1:]
    hs = hl + hr
    _, _, _, left3 = derivatives(path.cspl, s[m] - 1e-9)
    q3 = np.maximum(np.abs(p3[m, :n]), np.abs(left3[:, :n]))
    jerk_blocks = []
    for j in range(n):
        rest = _band(
            m,
            (
                -1.5 * p2[m, j] / hs + p1[m, j] / (hl * hs),
                -p1[m, j] * (1.0 / hr + 1.0 / hl) / hs,
                1.5 * p2[m, j] / hs + p1[m, j] / (hr * hs),
            ),
            g - 2,
            g,
        )
        if signed:
            sign = np.sign(p3[m, j])
            geo = _band(m, (0 * hs, sign * q3[:, j], 0 * hs), g - 2, g)
            jerk_blocks += [geo + rest, -(geo + rest)]
        else:
            geo = _band(m, (0 * hs, q3[:, j], 0 * hs), g - 2, g)
            jerk_blocks += [geo + rest, geo - rest]
    a_ub = sparse.vstack(blocks + jerk_blocks).tocsr()
    weight = np.concatenate([h[:1] / 2, hs / 2, h[-1:] / 2])
    duration = float("nan")
    for it in range(LP_ITERATIONS):
        xr = np.maximum(x, LP_FLOOR)
        jerk_rhs = np.concatenate([np.repeat(limits.jerk, g - 2) / np.tile(np.sqrt(xr[m]), n)] * 2)
        grow = LP_TRUST if it < LP_ITERATIONS - 1 else 0.0
        upper = np.minimum(xv, xr * (1.0 + grow))
        upper[0] = upper[-1] = 0.0
        cost = -weight / xr**1.5
        res = linprog(
            cost / np.max(np.abs(cost)),
            A_ub=a_ub,
            b_ub=np.concatenate(rhs + [jerk_rhs]),
            bounds=np.column_stack([np.zeros(g), upper]),
            method="highs",
        )
        if res.status != 0:
            break
        x = np.maximum(res.x, 0.0)
        sd = np.sqrt(x)
        with np.errstate(divide="ignore"):
            duration = float(np.sum(2.0 * h / (sd[:-1] + sd[1:])))
    return duration


def parse_overrides(items: list[str]) -> dict:
    """``key=value`` overrides of TimingParams fields, typed from the dataclass."""
    out = {}
    fields = {f.name: f.type for f in dataclasses.fields(TimingParams)}
    for item in items:
        key, value = item.split("=", 1)
        kind = fields[key]
        if kind in ("bool", bool):
            out[key] = value.lower() in ("1", "true", "yes")
        elif kind in ("int", int):
            out[key] = int(value)
        else:
            out[key] = float(value)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    ap.add_argument("--tool", default="sponge")
    ap.add_argument("--per-piece", action="store_true", help="one row per piece too")
    ap.add_argument("--lp", action="store_true", help="sequential-LP jerk-limited estimates")
    ap.add_argument("-t", action="append", default=[], help="TimingParams override key=value")
    args = ap.parse_args(argv)
    (strokes, limits, v_max, params), report = capture(args.tool)
    params = dataclasses.replace(params or TimingParams(), **parse_overrides(args.t))
    total = dict.fromkeys(CAUSES, 0.0)
    lp_total = {"signed": 0.0, "split": 0.0}
    executed, pieces, seconds, lp_seconds = 0.0, 0, 0.0, 0.0
    head = "stroke pieces " + " ".join(f"{c:>8}" for c in CAUSES) + " executed"
    print(head + ("  LP signed  LP split" if args.lp else ""))
    for k, stroke in enumerate(strokes):
        row = dict.fromkeys(CAUSES, 0.0)
        lp_row = {"signed": 0.0, "split": 0.0}
        parts = pieces_of(stroke, params)
        pieces += len(parts)
        for j, (q, sigma, contact) in enumerate(parts):
            t0 = time.perf_counter()
            seg, info = st._time_piece(q, sigma, contact, limits, v_max, params, 2 * k + 1, j)
            seconds += time.perf_counter() - t0
            cause = split(info)
            for c in CAUSES:
                row[c] += cause[c]
            executed += seg.duration
            if args.lp:
                t0 = time.perf_counter()
                for kind in lp_row:
                    lp_row[kind] += jerk_lp(q, sigma, limits, v_max, params, kind == "signed")
                lp_seconds += time.perf_counter() - t0
            if args.per_piece:
                print(
                    f"  {k:3d}.{j:<3d}  "
                    + " ".join(f"{cause[c]:8.3f}" for c in CAUSES)
                    + f" {seg.duration:8.3f}  waypoints {len(q)}, retimes {info['retimes']}"
                )
        for c in CAUSES:
            total[c] += row[c]
        for kind in lp_total:
            lp_total[kind] += lp_row[kind]
        lp = f"  {lp_row['signed']:9.3f} {lp_row['split']:9.3f}" if args.lp else ""
        cells = " ".join(f"{row[c]:8.3f}" for c in CAUSES)
        print(f"{k:6d} {len(parts):6d} {cells} {sum(row.values()):8.3f}{lp}")
    lp = f"  {lp_total['signed']:9.3f} {lp_total['split']:9.3f}" if args.lp else ""
    print("total        " + " ".join(f"{total[c]:8.3f}" for c in CAUSES) + f" {executed:8.3f}{lp}")
    lifts = report["transition_time"]
    best = total["optimum"] + lifts
    print(
        f"strokes {executed:.2f} s / optimum {total['optimum']:.2f} s = "
        f"{executed / total['optimum']:.3f}x; with the plan's lifts ({lifts:.2f} s): "
        f"{(executed + lifts) / best:.3f}x (1.06x allows {0.06 * best:.2f} s over the "
        f"optimum); {pieces} pieces; stroke timing {seconds:.2f} s"
    )
    if args.lp:
        for kind, value in lp_total.items():
            print(
                f"LP {kind}: strokes {value:.2f} s = {value / total['optimum']:.3f}x the "
                f"optimum; with the lifts {(value + lifts) / best:.3f}x, plus one ramp of "
                f"{st.ramp_width(limits, params, -1):.2f} s per piece "
                f"{(value + lifts + pieces * st.ramp_width(limits, params, -1)) / best:.3f}x"
            )
        print(f"LP time {lp_seconds:.2f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
