"""Joint limits at the samples: positions against the URDF, velocities and accelerations
against the robot file's limits (``PlanData`` limits replaced by the robot's, see
:func:`planner.check.check_plan`) and the URDF's velocity limits.
"""

from __future__ import annotations

import numpy as np

from ..errors import InvalidConfig
from .item import CheckItem, judge
from .plan_file import PlanData
from .replay import JointInfo, Replay
from .tolerances import CheckTolerances


def worst(values: np.ndarray) -> tuple[float, int, int]:
    """Largest entry of a (N, n) array ignoring NaN: (value, sample, joint); NaN if none."""
    if values.size == 0 or np.all(np.isnan(values)):
        return float("nan"), -1, -1
    flat = int(np.nanargmax(values))
    i, j = np.unravel_index(flat, values.shape)
    return float(values[i, j]), int(i), int(j)


def where(plan: PlanData, i: int, j: int) -> str:
    """``"sample i (t=... s), joint name"``."""
    return f"sample {i} (t={plan.time[i]:.4f} s), {plan.joint_names[j]}"


def velocity_bound(plan: PlanData, info: JointInfo) -> tuple[np.ndarray, list[str]]:
    """The binding velocity limit per joint, min(plan, URDF), shape (n,) [rad/s], and its source."""
    bound = np.fmin(plan.velocity_limit, info.velocity)
    source = [
        "robot" if p <= u else "URDF"
        for p, u in zip(plan.velocity_limit, info.velocity, strict=True)
    ]
    return bound, source


def check_positions(
    plan: PlanData, replay: Replay, ok: np.ndarray, tol: CheckTolerances
) -> CheckItem:
    """Largest excess over the URDF position limits (minus ``position_margin``) [rad], at
    the samples and on the quintic reconstruction between them, resampled at
    ``resample_rate`` (a reconstruction that crosses a limit between two samples inside it).

    Negative when every sample is inside: then it is minus the closest approach. The
    held joints (``robot.fixed_joints``) are checked too; continuous joints are skipped.
    """
    from .resample import position_excess_between  # (resample imports this module)

    info = replay.joint_info()
    lower = np.where(info.continuous, -np.inf, info.lower + tol.position_margin)
    upper = np.where(info.continuous, np.inf, info.upper - tol.position_margin)
    q = np.where(ok[:, None], plan.positions, np.nan)
    excess = np.fmax(lower - q, q - upper)
    excess[:, info.continuous] = np.nan
    value, i, j = worst(excess)
    detail = where(plan, i, j) if i >= 0 else "no bounded joint"
    sample: int | None = i if i >= 0 else None
    between, k, jb, t = position_excess_between(plan, ok, lower, upper, tol.resample_rate)
    if k >= 0 and not np.all(info.continuous) and between > value:
        value, sample = between, k
        detail = (
            f"between samples {k} and {k + 1} (t={t:.4f} s, on their reconstruction), "
            f"{plan.joint_names[jb]}"
        )
    for name, held, lower, upper in replay.fixed_joint_limits():
        e = max(lower + tol.position_margin - held, held - (upper - tol.position_margin))
        if not np.isfinite(value) or e > value:
            value, detail, sample = e, f"held joint {name} = {held}", None
    skipped = [n for n, c in zip(plan.joint_names, info.continuous, strict=True) if c]
    if skipped:
        detail += f"; continuous, not bounded: {', '.join(skipped)}"
    return judge("position_limits", value, 0.0, unit="rad", detail=detail, sample=sample)


def check_soft_limits(plan: PlanData, replay: Replay, ok: np.ndarray, honoured: bool) -> CheckItem:
    """Largest excess over the URDF's ``<safety_controller>`` soft limits [rad or m], at
    the samples, for the held joints (``robot.fixed_joints``) and for the joints the plan
    leaves at their neutral (0).

    A robot whose safety controller runs (a PR2) pushes a joint back inside them, so the
    arm would not follow a plan past them. Judged against 0 when the robot file honours
    them (``limits.soft_limits``, true by default: the planner holds them); an info row
    when it does not, and NaN (info) when the URDF gives none.
    """
    try:
        soft = replay.soft_limits()
    except InvalidConfig as exc:
        if honoured:
            raise
        return judge(
            "soft_limits", np.nan, None, unit="rad", detail=f"not read: {exc.message}", info=True
        )
    if not soft:
        return judge(
            "soft_limits",
            np.nan,
            None,
            unit="rad",
            detail="the URDF gives no soft limits",
            info=True,
        )
    names = list(plan.joint_names)
    lower = np.array([soft.get(n, (-np.inf, np.inf))[0] for n in names])
    upper = np.array([soft.get(n, (-np.inf, np.inf))[1] for n in names])
    q = np.where(ok[:, None], plan.positions, np.nan)
    value, i, j = worst(np.fmax(lower - q, q - upper))
    detail = where(plan, i, j) if i >= 0 else "no sample"
    sample: int | None = i if i >= 0 else None
    if value > 0:
        past = int(np.count_nonzero(np.any((q < lower) | (q > upper), axis=1)))
        lo, hi = soft[names[j]]
        detail += f" (soft limits [{lo:g}, {hi:g}]; {past} of {len(q)} samples past a soft limit)"
    held = [(n, v, "held joint") for n, v, _, _ in replay.fixed_joint_limits()]
    held += [(n, v, "joint at its neutral") for n, v in replay.neutral_values()]
    for name, at, what in held:
        if name in soft:
            e = max(soft[name][0] - at, at - soft[name][1])
            if not np.isfinite(value) or e > value:
                lo, hi = soft[name]
                value, sample = e, None
                detail = f"{what} {name} = {at:g} (soft limits [{lo:g}, {hi:g}])"
    if not honoured:
        detail += "; not held: the robot file sets limits.soft_limits: false"
    return judge(
        "soft_limits",
        value,
        None if not honoured else 0.0,
        unit="rad",
        detail=detail,
        sample=sample,
        info=not honoured,
    )


def check_samples(
    plan: PlanData, info: JointInfo, ok: np.ndarray, tol: CheckTolerances
) -> list[CheckItem]:
    """|velocity| / min(plan, URDF limit) and |acceleration| / plan limit at every sample."""
    vbound, vsource = velocity_bound(plan, info)
    items = []
    for name, values, bound, source in (
        ("velocity_samples", plan.velocities, vbound, vsource),
        (
            "acceleration_samples",
            plan.accelerations,
            plan.acceleration_limit,
            ["robot"] * len(plan.joint_names),
        ),
    ):
        ratio = np.where(ok[:, None], np.abs(values) / bound, np.nan)
        value, i, j = worst(ratio)
        detail = f"{where(plan, i, j)}, {source[j]} limit {bound[j]:.4g}" if i >= 0 else "no sample"
        items.append(
            judge(
                name,
                value,
                tol.sample_limit_factor,
                unit="x limit",
                detail=detail,
                sample=i if i >= 0 else None,
            )
        )
    return items
