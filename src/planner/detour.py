"""Detours for transition legs that raising cannot clear.

A transition is timed as rest-to-rest Ruckig legs along straight joint-space lines
(:mod:`planner.timing.transitions`). Raised via points (:func:`planner.pipeline.
clearance_waypoints`) keep a short lift above the surface, but a leg whose ends lie on
different IK branches (the UR5's elbow flipping from one side to the other between two
strokes on a wall) swings the whole arm through a straight joint-space line that no via
point along the surface normal changes: its middle reaches through the wall. Such a leg
needs a detour in joint space.

When the timing refuses a transition, :class:`Detour` judges each of its legs on the
same straight lines the timing follows, sampled every :data:`DETOUR_STEP` of the
largest joint's travel (:class:`LegJudge`: the tool's height above the surface and the
collision scene's slack). A failing leg a -> b gets the first candidate, in order of
increasing joint-space length, whose legs all pass:

* one via point on the line from the leg's joint-space midpoint to the rest pose, at the
  fractions :data:`DETOUR_BLENDS` (the rest pose is where every plan starts and ends, so
  it is a configuration the robot file vouches for; the fraction 1 is the rest pose itself);
* one via point that moves the joints one after the other: the first ``k`` joints of
  ``b`` with the others of ``a`` (the proximal joints first), or the reverse (the distal
  joints first), for k = 1 .. n - 1;
* around the obstacle: at the leg's sample where a pair of the collision scene is deepest
  inside its distance, the least-norm joint step that the pair's distance gradient
  (coal's witness points) says moves it out by :data:`DETOUR_PUSH` more than the
  missing distance (:meth:`planner.transition_scene.TransitionScene.push`), repeated from
  the pushed point while a leg to it still collides (at most :data:`DETOUR_PUSHES`).

When no single via point clears the leg, two are tried: a candidate c whose one side
passes (a -> c or c -> b) and, on its failing side, the first candidate of the list
above for that shorter leg that clears it (the UR5 approaching a wall from rest swings
its wrist 3.7 rad: first the elbow, then the wrist, then the rest of the way).

Candidates are joint configurations, not poses: they need no IK, and each is verified
by the same judge. A leg no candidate clears is left as it is; the timing then raises
its first refusal, the typed error (:class:`~planner.errors.CollisionUnavoidable` or
:class:`~planner.errors.TimingInfeasible`) naming it. Everything here is deterministic.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from .timing.transitions import CollisionHook

#: Largest joint travel between two judged samples of a leg [rad]: a tool 1 m from the
#: joint moves 1 cm between samples, well inside the 1 cm floor the judge asks for.
DETOUR_STEP = 0.01

#: Fewest samples judged per leg [-] (short lifts: as the raising rounds sample them).
DETOUR_MIN_SAMPLES = 32

#: Fractions of the way from a failing leg's joint-space midpoint to the rest pose at
#: which a via point is tried [-]; 1 is the rest pose itself.
DETOUR_BLENDS = (0.5, 0.75, 1.0)

#: Distances beyond the missing one by which a push around the obstacle moves the pair
#: out, to first order [m]: the scene's linearization holds over a few cm, so the push is
#: tried small first and then larger (the judge verifies each).
DETOUR_PUSH = (0.02, 0.05, 0.10)

#: Pushes from the pushed point, at most, per push distance [-].
DETOUR_PUSHES = 3


def leg_samples(
    a: np.ndarray, b: np.ndarray, minimum: int = DETOUR_MIN_SAMPLES, step: float = DETOUR_STEP
) -> np.ndarray:
    """Configurations on the straight line a -> b (n,), shape (K, n): at least ``minimum``,
    and no joint travels more than ``step`` [rad] between two."""
    k = max(int(minimum), int(math.ceil(float(np.max(np.abs(b - a))) / step)) + 1)
    s = np.linspace(0.0, 1.0, k)
    return a[None, :] + s[:, None] * (b - a)[None, :]


class LegJudge:
    """How far a straight joint-space leg stays from failing the timing's proofs.

    The leg's tool height must stay above ``min(floor, linear blend of its end heights)
    - slack`` (ends outside the footprint count as ``floor``), and the collision hook's
    slack above ``-tolerance``, at every sample of :func:`leg_samples`.

    Args:
        heights: angles (K, n) [rad] -> tool height above the surface (K,) [m], +inf off
            the footprint (:func:`planner.pipeline._clearance`).
        collision: the transitions' collision hook, or ``None``.
        floor: height the middle of a leg keeps [m] (``CLEARANCE_FLOOR``).
        slack: accepted sag below the blended requirement [m] (``CLEARANCE_SLACK``).
        lower, upper: the joint bounds every sample keeps, (n,) [rad] (the robot's
            limits less its position margin); ``None``: unbounded.
    """

    def __init__(
        self,
        heights: Callable[[np.ndarray], np.ndarray],
        collision: CollisionHook | None,
        floor: float,
        slack: float,
        lower: np.ndarray | None = None,
        upper: np.ndarray | None = None,
    ) -> None:
        self.lower = None if lower is None else np.asarray(lower, dtype=float)
        self.upper = None if upper is None else np.asarray(upper, dtype=float)
        self.heights = heights
        self.collision = collision
        self.floor = float(floor)
        self.slack = float(slack)

    def margin(self, a: np.ndarray, b: np.ndarray) -> float:
        """The leg's worst margin [m]: >= 0 when it passes, the depth of its failure else
        (-inf for an end outside the joint bounds; the line between two ends inside stays
        inside)."""
        for bound, sign in ((self.lower, 1.0), (self.upper, -1.0)):
            if bound is not None and np.any(sign * (np.vstack([a, b]) - bound) < 0.0):
                return -math.inf
        line = leg_samples(a, b)
        s = np.linspace(0.0, 1.0, line.shape[0])
        h = np.asarray(self.heights(line), dtype=float)
        ends = np.minimum(h[[0, -1]], self.floor)
        required = np.minimum(self.floor, (1.0 - s) * ends[0] + s * ends[1]) - self.slack
        worst = float(np.min(h - required))
        if self.collision is not None and worst >= 0.0:
            slack, _ = self.collision.angle_clearances(line)
            worst = min(worst, float(np.min(slack)) + self.collision.tolerance)
        return worst

    def chain(self, points: np.ndarray) -> float:
        """The worst :meth:`margin` over the legs of ``points`` (M, n) [m]."""
        return min(self.margin(points[j], points[j + 1]) for j in range(points.shape[0] - 1))


def _candidates(a: np.ndarray, b: np.ndarray, rest: np.ndarray) -> list[np.ndarray]:
    """Via points of a detour for the leg a -> b, shortest detour first."""
    out: list[np.ndarray] = []
    mid = 0.5 * (a + b)
    if np.max(np.abs(mid - rest)) > 0.0:
        out += [mid + f * (rest - mid) for f in DETOUR_BLENDS]
    n = a.size
    for k in range(1, n):
        out.append(np.concatenate([b[:k], a[k:]]))
        out.append(np.concatenate([a[:k], b[k:]]))
    length = [float(np.sum(np.abs(c - a)) + np.sum(np.abs(b - c))) for c in out]
    order = sorted(range(len(out)), key=lambda i: length[i])  # stable: ties keep their order
    return [out[i] for i in order]


def _pushed(judge: LegJudge, a: np.ndarray, b: np.ndarray) -> list[np.ndarray]:
    """Via points around the obstacle of the leg a -> b (see the module docstring)."""
    hook = judge.collision
    if hook is None or not hasattr(hook, "push"):
        return []
    line = leg_samples(a, b)
    slack, _ = hook.angle_clearances(line)
    i = int(np.argmin(slack))
    if not slack[i] < 0.0:
        return []
    out = []
    for extra in DETOUR_PUSH:
        via = line[i]
        for _ in range(DETOUR_PUSHES):
            depth, step = hook.push(via)
            if not depth < 0.0:
                break
            via = via + step * (1.0 - extra / depth)  # depth < 0: out by |depth| + extra
        out.append(via)
    return out


def detour_leg(judge: LegJudge, a: np.ndarray, b: np.ndarray, rest: np.ndarray):
    """The via points (k, n), k = 1 or 2, of the first candidate detour that passes, or
    ``None`` (see the module docstring)."""
    sides = []
    for via in [*_candidates(a, b, rest), *_pushed(judge, a, b)]:
        first, second = judge.margin(a, via), judge.margin(via, b)
        if first >= 0.0 and second >= 0.0:
            return via[None, :]
        sides.append((via, first, second))
    for via, first, second in sides:
        if first >= 0.0:  # a -> via passes: clear via -> b
            for extra in _candidates(via, b, rest):
                if judge.margin(via, extra) >= 0.0 and judge.margin(extra, b) >= 0.0:
                    return np.vstack([via, extra])
        elif second >= 0.0:  # via -> b passes: clear a -> via
            for extra in _candidates(a, via, rest):
                if judge.margin(a, extra) >= 0.0 and judge.margin(extra, via) >= 0.0:
                    return np.vstack([extra, via])
    return None


class Detour:
    """The timing's detour hook (:data:`planner.timing.plan.DetourHook`): for a refused
    transition, its via points with one or two detour via points in each leg the judge
    fails.

    Args:
        judge: the leg judge.
        rest: the rest pose (n,) [rad].
        duplicate_tol: legs shorter than this (max-abs) are dropped by the timing [rad].
    """

    def __init__(self, judge: LegJudge, rest: np.ndarray, duplicate_tol: float) -> None:
        self.judge = judge
        self.rest = np.asarray(rest, dtype=float)
        self.duplicate_tol = float(duplicate_tol)

    def __call__(self, start: np.ndarray, via: np.ndarray, end: np.ndarray) -> np.ndarray | None:
        """(start (n,), via (M, n), end (n,)) [rad] -> new via points (M', n), or ``None``
        when no failing leg has a detour that passes."""
        pts = np.vstack([np.reshape(start, (1, -1)), np.reshape(via, (-1, self.rest.size))])
        pts = np.vstack([pts, np.reshape(end, (1, -1))])
        out: list[np.ndarray] = []
        changed = False
        for j in range(pts.shape[0] - 1):
            a, b = pts[j], pts[j + 1]
            if j > 0:
                out.append(a)
            if np.max(np.abs(b - a)) <= self.duplicate_tol or self.judge.margin(a, b) >= 0.0:
                continue
            extra = detour_leg(self.judge, a, b, self.rest)
            if extra is not None:
                out.extend(extra)
                changed = True
        return np.array(out).reshape(-1, pts.shape[1]) if changed else None
