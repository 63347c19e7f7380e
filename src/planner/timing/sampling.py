"""Assembly of timed segments into one trajectory sampled at a fixed period.

Every segment lasts an integer number ``n_i`` of periods ``dt`` (strokes are
slowed to the next multiple, Ruckig legs are discretized by Ruckig), so the
plan's samples are ``t_k = k dt`` exactly, ``k = 0 .. sum(n_i)``, and every
segment boundary is a sample. At a boundary both segments are at rest at the
same position with zero acceleration (Ruckig legs and box-filtered strokes alike), so
accelerations are continuous across the plan; the sample takes the next segment's
state, the last sample is the last segment's end.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..errors import PlanningError
from ..trajectory import JointTrajectory
from .segment import TimedSegment

JUNCTION_TOL = 1e-6
"""Max joint-position mismatch [rad] where two segments meet; both are built from the
same waypoint, so anything larger is a bug in the segments, not noise."""


def assemble(
    segments: Sequence[TimedSegment], joint_names: Sequence[str], dt: float, start: np.ndarray
) -> JointTrajectory:
    """Sample ``segments`` back to back at period ``dt`` [s].

    Args:
        segments: rest-to-rest segments in plan order (zero-length ones are skipped).
        joint_names: the joints, shape (n,).
        dt: output sample period [s]; every segment's ``dt`` must equal it.
        start: position of the first sample if there are no segments, shape (n,) [rad].

    Returns:
        The trajectory, K = sum(n_steps) + 1 samples; ``meta`` holds ``dt`` and the
        sample index where each segment starts (``segment_starts``: [index, kind, segment]).
    """
    n = len(joint_names)
    segs = [s for s in segments if s.n_steps > 0]
    total = sum(s.n_steps for s in segs)
    q = np.empty((total + 1, n))
    qd = np.zeros((total + 1, n))
    qdd = np.zeros((total + 1, n))
    contact = np.zeros(total + 1, dtype=bool)
    q[0] = start
    k0 = 0
    starts = []
    for i, seg in enumerate(segs):
        if seg.dt != dt:
            raise PlanningError(f"segment {seg.segment}: period {seg.dt} s differs from dt {dt} s")
        last = i == len(segs) - 1
        j = np.arange(seg.n_steps + (1 if last else 0))
        p, v, a, c = seg.evaluate(j * dt)
        q[k0 : k0 + len(j)] = p
        qd[k0 : k0 + len(j)] = v
        qdd[k0 : k0 + len(j)] = a
        contact[k0 : k0 + len(j)] = c
        starts.append([k0, seg.kind, seg.segment])
        k0 += seg.n_steps
    _check_junctions(segs, dt)
    return JointTrajectory(
        joint_names=tuple(joint_names),
        time=np.arange(total + 1) * dt,
        positions=q,
        velocities=qd,
        accelerations=qdd,
        contact=contact,
        meta={"dt": dt, "segment_starts": starts},
    )


def _check_junctions(segs: Sequence[TimedSegment], dt: float) -> None:
    """Each segment must end where the next begins; a gap is a bug (PlanningError, exit 1)."""
    for a, b in zip(segs[:-1], segs[1:], strict=True):
        pa = a.evaluate(np.array([a.n_steps * dt]))[0][0]
        pb = b.evaluate(np.array([0.0]))[0][0]
        gap = float(np.max(np.abs(pa - pb)))
        if gap > JUNCTION_TOL:
            raise PlanningError(f"segment {b.segment} starts {gap:.3e} rad from the previous end")
