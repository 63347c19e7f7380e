"""Checks on the numbers themselves: all finite, time strictly increasing at a fixed
period, and the duration the plan reports."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from .item import CheckItem, judge
from .plan_file import PlanData
from .tolerances import CheckTolerances


def finite_samples(plan: PlanData) -> np.ndarray:
    """Mask of samples whose time, positions, velocities and accelerations are all finite, (N,)."""
    return (
        np.isfinite(plan.time)
        & np.all(np.isfinite(plan.positions), axis=1)
        & np.all(np.isfinite(plan.velocities), axis=1)
        & np.all(np.isfinite(plan.accelerations), axis=1)
    )


def header_finite(plan: PlanData) -> bool:
    """Whether every number outside the samples (robot, tool, surface, limits) is finite."""
    return all(np.all(np.isfinite(v)) for v in plan.header_numbers.values())


def check_finite(plan: PlanData) -> CheckItem:
    """Count the non-finite numbers of the plan; name the first (header fields first)."""
    header = [k for k, v in plan.header_numbers.items() for x in v if not np.isfinite(x)]
    count, first, sample_where = len(header), None, ""
    arrays = {
        "time_from_start": plan.time[:, None],
        "positions": plan.positions,
        "velocities": plan.velocities,
        "accelerations": plan.accelerations,
    }
    for key, arr in arrays.items():
        rows, cols = np.nonzero(~np.isfinite(arr))
        count += rows.size
        if rows.size and (first is None or rows[0] < first):
            first = int(rows[0])
            joint = f"[{cols[0]}] ({plan.joint_names[cols[0]]})" if key != "time_from_start" else ""
            sample_where = f"points[{first}].{key}{joint}"
    if count == 0:
        return judge("finite", 0, 0, unit="numbers", detail="every number is finite")
    where = header[0] if header else sample_where
    return judge("finite", count, 0, unit="numbers", sample=first, detail=f"first: {where}")


def grid_period(plan: PlanData, tol: CheckTolerances) -> float:
    """The period the spacings are judged against [s]: ``tol.period``, else the mean
    spacing (the duration over the spacings; the median of spacings rounded to 6 decimals
    is the rounded one, 0.003333 s for 1/300 s, and a correct stamp is then 1 us off), or
    the median when a time is not finite."""
    if tol.period is not None:
        return float(tol.period)
    t = plan.time
    if np.all(np.isfinite(t)):
        return float((t[-1] - t[0]) / (t.size - 1))
    dt = np.diff(t)
    return float(np.median(dt[np.isfinite(dt)]))


def on_grid(plan: PlanData, tol: CheckTolerances) -> PlanData:
    """``plan`` with its times moved onto the exact grid ``t0 + i * period`` when every
    spacing is within ``period_tolerance`` of the period (:func:`grid_period`), else as it
    is: what the derivative checks read (see ``CheckTolerances.period``)."""
    t = plan.time
    if t.size < 2 or not np.all(np.isfinite(t)):
        return plan
    period = grid_period(plan, tol)
    if not np.all(np.abs(np.diff(t) - period) <= tol.period_tolerance):
        return plan
    return replace(plan, time=t[0] + period * np.arange(t.size))


def check_time(plan: PlanData, tol: CheckTolerances) -> list[CheckItem]:
    """Strictly increasing time, and spacings equal to the period within ``period_tolerance``."""
    t = plan.time
    if t.size < 2:
        return [
            judge(
                "time_increasing",
                np.nan,
                0.0,
                unit="s",
                relation=">",
                detail="a trajectory needs at least two samples",
            )
        ]
    dt = np.diff(t)
    ok = np.isfinite(dt)
    if not np.any(ok):
        return [
            judge(
                "time_increasing",
                np.nan,
                0.0,
                unit="s",
                relation=">",
                detail="no finite time spacing",
            )
        ]
    i = int(np.nanargmin(np.where(ok, dt, np.nan)))
    items = [
        judge(
            "time_increasing",
            dt[i],
            0.0,
            unit="s",
            relation=">",
            sample=i + 1,
            detail=f"smallest spacing between samples {i} and {i + 1}",
        )
    ]
    period = grid_period(plan, tol)
    dev = np.where(ok, np.abs(dt - period), np.nan)
    j = int(np.nanargmax(dev))
    source = "required" if tol.period is not None else "mean spacing"
    items.append(
        judge(
            "fixed_period",
            dev[j],
            tol.period_tolerance,
            unit="s",
            sample=j + 1,
            detail=f"period {period:.6g} s ({source}); worst between samples "
            f"{j} and {j + 1}: {dt[j]:.6g} s",
        )
    )
    return items


def check_reported_duration(plan: PlanData, tol: CheckTolerances) -> CheckItem:
    """``duration_reported``: how far the plan's ``report.duration`` is from the time of its
    last sample [s] (a summary that misstates the trajectory it sums up); info when the
    plan reports none."""
    last = float(plan.time[-1]) if plan.time.size else np.nan
    if plan.reported_duration is None:
        return judge(
            "duration_reported", last, None, unit="s", detail="no report.duration", info=True
        )
    return judge(
        "duration_reported",
        abs(plan.reported_duration - last),
        tol.duration_mismatch,
        unit="s",
        detail=f"reported {plan.reported_duration:.9g} s, last sample at {last:.9g} s",
    )
