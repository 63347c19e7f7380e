"""The timing stage's entry point: strokes and transitions -> one sampled trajectory.

Plan sequence (segment indices): transition 0 (approach: rest -> via -> start of
stroke 0), stroke 0, transition 1 (end of stroke 0 -> lifts -> start of stroke 1),
..., stroke S-1, transition S (return: end of stroke S-1 -> via -> rest). Stroke k
is segment 2k + 1 and transition k is segment 2k.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import CollisionUnavoidable, InvalidConfig, TimingInfeasible
from ..trajectory import JointTrajectory
from .inputs import Limits, StrokeInput, TimingParams, TransitionInput
from .sampling import assemble
from .segment import TimedSegment
from .strokes import time_stroke
from .transitions import CollisionHook, MinHeight, time_transition

DetourHook = Callable[[np.ndarray, np.ndarray, np.ndarray], "np.ndarray | None"]
"""(start (n,), via (M, n), end (n,)) [rad] -> other via points (M', n) for a transition
the timing refused, or ``None`` when the caller has none (the refusal stands)."""


@dataclass(frozen=True)
class TimedPlan:
    """The timed plan.

    Attributes:
        trajectory: the whole motion sampled at ``params.dt``.
        report: durations and proofs (see :func:`time_plan`); JSON-ready, deterministic
            (no wall-clock times), meant for the plan JSON's ``report.timings``.
    """

    trajectory: JointTrajectory
    report: dict[str, Any]


def time_plan(
    strokes: Sequence[StrokeInput],
    transitions: Sequence[TransitionInput],
    rest: np.ndarray,
    limits: Limits,
    v_max: float,
    params: TimingParams | None = None,
    min_height: MinHeight | None = None,
    collision: CollisionHook | None = None,
    detour: DetourHook | None = None,
) -> TimedPlan:
    """Time a whole plan: TOPP-RA on strokes, Ruckig on transitions, fixed-period samples.

    Args:
        strokes: S strokes, each a joint path with arc length and contact flags.
        transitions: S + 1 transitions; transition k holds the via points between the
            end of stroke k-1 (or ``rest``) and the start of stroke k (or ``rest``).
        rest: the rest pose, start and end of the plan, shape (n,) [rad].
        limits: joint velocity/acceleration/jerk limits (all three bind everywhere).
        v_max: cleaning-speed cap of the contact point along the surface [m/s].
        params: timing parameters (defaults: ``TimingParams()``).
        min_height: optional clearance hook for transitions,
            angles (K, n) -> tool height above the surface (K,) [m].
        collision: optional collision hook for transitions (the planner's collision
            scene, :class:`~planner.timing.transitions.CollisionHook`).
        detour: optional: when a transition is refused (it dips below the surface, a
            sample collides, or Ruckig fails), its via points are replaced by what this
            returns and the transition is timed once more; ``None`` from it, or a second
            refusal, raises the first refusal. Transitions that pass never call it.

    Returns:
        TimedPlan. ``report`` keys: ``dt``, ``jerk_limited`` (True when the strokes,
        like the transitions, are proven within the jerk limits at ``proof_period``:
        ``params.stroke_jerk``), ``duration``, ``stroke_time``,
        ``transition_time``, ``contact_time`` [s]; ``strokes`` (per stroke: segment,
        waypoints, pieces, corners, contact_length [m], lower_bound = contact_length /
        v_max, optimum = TOPP-RA's duration under the velocity, acceleration and cleaning-
        speed limits, capped_optimum = the same with the jerk path-speed cap, executed, their
        ratio, retimes, worst velocity/acceleration/jerk ratios, ramp = the box-filter
        windows [s], warp = the time added by local slow-downs [s], time_scale);
        ``transitions`` (segment,
        legs, duration); ``proof`` (check_period, limit_tolerance, worst ratios).

    Raises:
        TimingInfeasible: a segment cannot be timed within the limits (names the segment
            and the library's status).
        CollisionUnavoidable: a transition sample comes too close in the collision scene.
        InvalidConfig: inconsistent inputs (counts, shapes, non-finite v_max).
    """
    params = TimingParams() if params is None else params
    n = limits.dof
    if len(transitions) != len(strokes) + 1:
        raise InvalidConfig(
            f"need {len(strokes) + 1} transitions for {len(strokes)} strokes, "
            f"got {len(transitions)}",
            field="transitions",
        )
    rest = np.asarray(rest, dtype=float)
    if rest.shape != (n,) or not np.all(np.isfinite(rest)):
        raise InvalidConfig(f"must be {n} finite angles, got shape {rest.shape}", field="rest")
    if not math.isfinite(float(v_max)):
        raise InvalidConfig(f"must be finite, got {v_max}", field="v_max")
    timed = [
        time_stroke(st, limits, float(v_max), params, segment=2 * k + 1)
        for k, st in enumerate(strokes)
    ]
    ends = [rest] + [t.end for t in timed]
    starts = [t.start for t in timed] + [rest]
    segments: list[TimedSegment] = []
    trans_report = []
    for k, tr in enumerate(transitions):
        hooks = dict(segment=2 * k, min_height=min_height, collision=collision)
        try:
            legs = time_transition(ends[k], tr.via, starts[k], limits, params, **hooks)
        except (TimingInfeasible, CollisionUnavoidable) as refusal:
            via = None if detour is None else detour(ends[k], tr.via, starts[k])
            if via is None:
                raise
            try:
                legs = time_transition(ends[k], via, starts[k], limits, params, **hooks)
            except (TimingInfeasible, CollisionUnavoidable):
                raise refusal from None
        segments.extend(legs)
        trans_report.append(
            {"segment": 2 * k, "legs": len(legs), "duration": sum(leg.duration for leg in legs)}
        )
        if k < len(timed):
            segments.extend(timed[k].pieces)
    traj = assemble(segments, limits.joint_names, params.dt, rest)
    stroke_report = [{"segment": 2 * k + 1, **t.report} for k, t in enumerate(timed)]
    stroke_time = float(sum(s["executed"] for s in stroke_report))
    transition_time = float(sum(t["duration"] for t in trans_report))
    report = {
        "dt": params.dt,
        # the claim the 1 kHz proof backs: jerk within the limits on the whole plan
        # (transitions are always jerk-limited, strokes with ``stroke_jerk``)
        "jerk_limited": bool(params.stroke_jerk),
        "duration": traj.duration,
        "stroke_time": stroke_time,
        "transition_time": transition_time,
        "contact_time": float(np.count_nonzero(traj.contact) * params.dt),
        "strokes": stroke_report,
        "transitions": trans_report,
        "proof": {
            "check_period": params.proof_period,
            "limit_tolerance": params.limit_tolerance,
            "stroke_velocity_ratio": max((s["velocity_ratio"] for s in stroke_report), default=0.0),
            "stroke_acceleration_ratio": max(
                (s["acceleration_ratio"] for s in stroke_report), default=0.0
            ),
            "stroke_jerk_ratio": max((s["jerk_ratio"] for s in stroke_report), default=0.0),
        },
    }
    return TimedPlan(trajectory=traj, report=report)
