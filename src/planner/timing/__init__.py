"""Timing of joint paths: TOPP-RA on strokes, Ruckig on transitions, fixed-period samples.

Entry point::

    plan = time_plan(strokes, transitions, rest, limits, v_max, params, min_height=None)
    plan.trajectory   # JointTrajectory at params.dt (default 0.01 s)
    plan.report       # per-stroke optimum / executed / lower-bound durations, proofs

* ``strokes``: list of :class:`StrokeInput` (angles (N, n) [rad], contact arc length
  s (N,) [m] or ``StrokeInput.from_positions`` with contact positions (N, 3) [m],
  contact flags (N,)).
* ``transitions``: S + 1 :class:`TransitionInput` (via points (M, n) [rad]):
  approach (rest -> stroke 0), between strokes (end -> lift above it -> lift above
  the next start -> next start: via = the two lift points), return (-> rest).
* ``limits``: :class:`Limits` (joint_names, velocity, acceleration, jerk, each (n,)).
* ``v_max``: the tool's cleaning-speed cap along the surface [m/s].

Guarantees: every segment starts and ends at rest and its duration is a multiple
of ``dt``; every segment is proven by dense resampling at ``check_period`` (1 kHz)
to keep |qd| <= (1 + 1e-3) vmax, |qdd| <= (1 + 1e-3) amax and, on strokes, the
contact speed <= (1 + 1e-3) v_max; failures raise
:class:`~planner.errors.TimingInfeasible` (segment index, library status).
Modules: :mod:`.strokes` (TOPP-RA), :mod:`.transitions` (Ruckig), :mod:`.sampling`
(assembly), :mod:`.segment` (segments, the dense proof), :mod:`.inputs` (data in).
"""

from .inputs import Limits, StrokeInput, TimingParams, TransitionInput
from .plan import TimedPlan, time_plan
from .sampling import assemble
from .segment import LimitRatios, TimedSegment, limit_ratios
from .strokes import StrokeTiming, time_stroke
from .transitions import MinHeight, time_transition

__all__ = [
    "LimitRatios",
    "Limits",
    "MinHeight",
    "StrokeInput",
    "StrokeTiming",
    "TimedPlan",
    "TimedSegment",
    "TimingParams",
    "TransitionInput",
    "assemble",
    "limit_ratios",
    "time_plan",
    "time_stroke",
    "time_transition",
]
