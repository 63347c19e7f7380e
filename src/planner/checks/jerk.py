"""Jerk between samples against the robot's jerk limits, wherever the plan claims they hold.

The mean jerk over an interval, ``|a_{i+1} - a_i| / h``, never exceeds the bound of a
jerk-limited motion (a Ruckig profile keeps it exactly), so it is a test that such a
plan passes and a plan with an acceleration step fails. The plan claims jerk limits on its
transitions (intervals whose two samples are off the surface) always, and on its strokes
(every other interval) when ``report.timings.jerk_limited`` is true. Strokes that make no
such claim get an ``info`` row: their jerk is reported, never "passed".
"""

from __future__ import annotations

import numpy as np

from .item import CheckItem, judge
from .plan_file import PlanData
from .tolerances import CheckTolerances


def check_jerk(plan: PlanData, tol: CheckTolerances) -> list[CheckItem]:
    """``jerk_transitions`` and ``jerk_strokes``: the largest mean jerk of an interval over
    the robot's jerk limit (``plan.jerk_limit`` holds the robot file's) [x limit]."""
    t, a = plan.time, plan.accelerations
    h = np.diff(t)
    free = ~plan.contact[:-1] & ~plan.contact[1:]
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.abs(np.diff(a, axis=0)) / h[:, None] / plan.jerk_limit
    ratio = np.where((h > 0)[:, None], ratio, np.nan)
    items = []
    for name, mask, claimed, what in (
        ("jerk_transitions", free, True, "transitions (off the surface)"),
        ("jerk_strokes", ~free, plan.jerk_limited, "strokes"),
    ):
        part = np.where(mask[:, None], ratio, -np.inf)
        if not mask.any() or h.size == 0:
            items.append(judge(name, 0.0, None, unit="x limit", detail=f"no {what}"))
            continue
        flat = np.where(np.isnan(part), np.inf, part)
        i, j = np.unravel_index(int(np.argmax(flat)), flat.shape)
        detail = (
            f"samples {int(i)}-{int(i) + 1} (t={plan.time[i]:.4f} s), {plan.joint_names[j]}: "
            f"{float(part[i, j]) * plan.jerk_limit[j]:.5g} vs robot limit {plan.jerk_limit[j]:.4g}"
        )
        if not claimed:
            detail += " (not jerk-limited: report.timings.jerk_limited is not true)"
        items.append(
            judge(
                name,
                part[i, j],
                tol.jerk_factor,
                unit="x limit",
                detail=detail,
                sample=int(i),
                info=not claimed,
            )
        )
    return items
