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

Guarantees: every segment starts and ends at rest with zero acceleration and its
duration is a multiple of ``dt``, so accelerations are continuous over the whole
plan; every segment is proven by dense resampling at ``proof_period`` (1 kHz, or ``dt`` above it) to
keep |qd| <= vmax, |qdd| <= amax less ``interpolation_margin * jerk * dt`` (room for
a quintic reconstruction between samples) and, on strokes, the contact speed <= v_max
and, with ``params.stroke_jerk`` (the default), |qddd| <= (1 + 1e-3) jerk (the report's
``jerk_limited`` says which); failures raise
:class:`~planner.errors.TimingInfeasible` (segment index, library status).
Strokes are TOPP-RA's profile box-filtered to be jerk-bounded (:mod:`.profile`);
each rest-to-rest piece costs about one window ``max_j(a_j / J_j)`` over TOPP-RA, and
the jerk-limited strokes a path-speed cap where the path's own third derivative is large.
Modules: :mod:`.strokes` (TOPP-RA), :mod:`.profile` (the box filter),
:mod:`.transitions` (Ruckig), :mod:`.sampling` (assembly), :mod:`.segment`
(segments, the dense proof), :mod:`.warp` (local slow-downs of a piece's clock),
:mod:`.geometry` (spline derivatives, shared toppra constraints), :mod:`.inputs` (data in).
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
