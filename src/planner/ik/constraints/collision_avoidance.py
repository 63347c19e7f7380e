"""Collision avoidance: which rows keep every close pair of the scene at its margin?

A velocity damper on the step (as mink's collision-avoidance limit and pink's barriers):
for each pair (a, b) of :class:`~planner.ik.collision_scene.CollisionScene` at signed
distance ``d`` with required distance ``d_s`` (the margin) and distance gradient
``g = n . (J_b(p_b) - J_a(p_a))`` (shape (7,) [m/rad]), the first-order distance after
the step ``d + g dq`` may approach ``d_s`` by at most ``gain`` of the remaining slack:

    g dq >= -gain (d - d_s - tolerance)

so a pair farther away closes in at most geometrically on ``d_s + tolerance``, and a pair
nearer is pushed out by ``gain`` of its deficit; the exact check accepts
``d >= d_s - tolerance``, which leaves two tolerances for the curvature of the hulls that
the first-order row does not see. Only
the ``n_rows`` pairs of least slack among those whose distance is within ``activation``
of their required distance get rows; the rest are unbounded filler rows. Rows are
normalised by ``tolerance`` (1 = one tolerance). The rows carry no cost.

The step solver first asks :meth:`CollisionAvoidance.proves` whether the unconstrained
step already meets every row: by the pairs' gradient bounds, or else by each pair's own
row at the step (its gradient at the measured witnesses), without writing the rows.

Measuring is lazy where a bound decides: :meth:`CollisionAvoidance.floor` bounds the
least slack at new angles from the scene's motion bounds (no kinematics, no coal), and
``proves`` tries those bounds before it measures. The tracking measures only where the
bound is negative or a step needs the rows, so every decision is the measured one.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..collision_scene import CollisionScene, Proximity
from .base import Inequalities, Step

#: What a proof (:meth:`CollisionAvoidance.proves`) keeps to spare [m]: more than the
#: rounding of the rows' values (1e-15 m), far below the 1e-3 of a tolerance the step's
#: check lets a row miss by.
PROOF_MARGIN = 1e-12

#: A :class:`_Bounds` holds the pairs whose slack bound is within this of ``activation``
#: [m]: the larger, the farther the angles may move before it is made again, and the
#: more pairs each use of it bounds.
BOUNDS_SLACK = 0.1


class _Bounds(NamedTuple):
    """Slack bounds at some angles that bound the slack near them without measuring
    (:meth:`CollisionAvoidance.floor`): a pair's slack changes by at most its motion
    weights (:attr:`~..collision_scene.CollisionScene.motion_weights`) times the change
    of the angles.

    Attributes:
        angles: the joint angles the bounds hold at, shape (7,) [rad].
        pairs: the pairs whose slack bound there is below ``activation`` plus
            :data:`BOUNDS_SLACK`, shape (k,).
        slack: their slack bounds there, shape (k,) [m].
        weights: their motion weights, shape (k, 7) [m/rad].
        gradients: their gradient weights, shape (k, 7) [m/rad].
        rest: the least slack bound of every other pair there [m] (+inf: none).
    """

    angles: np.ndarray
    pairs: np.ndarray
    slack: np.ndarray
    weights: np.ndarray
    gradients: np.ndarray
    rest: float


class CollisionAvoidance:
    """``g_k dq >= -gain (d_k - d_s,k - tolerance)`` for the closest pairs (``n_rows`` rows).

    Args:
        scene: the planning scene (robot hulls, table, required distances).
        to_config: unwrapped angles (7,) [rad] -> configuration (nq,) of the scene's model.
        activation: pairs whose distance is within this of their required distance
            get rows [m].
        gain: the damper's gain per step, (0, 1] [-].
        tolerance: accepted violation of the required distance at the exact check, and
            the rows' unit [m].
        n_rows: number of rows (the closest pairs).
        max_step: the trust region of a step near a pair [rad] (``None``: unbounded); a
            pair inside its margin is pushed out by at most half of what a step of this
            size can achieve along its gradient.
    """

    name = "collision_avoidance"

    def __init__(
        self,
        scene: CollisionScene,
        to_config,
        activation: float,
        gain: float,
        tolerance: float,
        n_rows: int,
        max_step: float | None = None,
    ) -> None:
        self.scene = scene
        self.to_config = to_config
        self.activation = float(activation)
        self.gain = float(gain)
        self.tol = float(tolerance)
        self.n_rows = int(n_rows)
        self.max_step = max_step
        self._key: bytes | None = None
        self._prox: Proximity | None = None
        self._q = np.zeros(0)
        self._slack: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        # (least slack [m], its pair) of the cached proximity, as Python values
        self._least: tuple[float, int] | None = None
        # :meth:`floor`'s angles (bytes; None once measured there), configuration, the
        # least of its slack bounds [m] and the slack bounds of the pairs of its bounds
        # there [m]; the bounds it reads (made again after a measurement)
        self._bound_key: bytes | None = None
        self._bound_q = np.zeros(0)
        self._floor = -np.inf
        self._bound_slack = np.zeros(0)
        self._bounds: _Bounds | None = None
        # the largest motion weight of any pair per joint [m/rad]
        self._max_weights = scene.motion_weights.max(axis=0, initial=0.0)

    def reset(self) -> None:
        """Forget the cached measurement (after the scene's required distances changed)."""
        self._key, self._prox, self._slack, self._least = None, None, None, None
        self._bound_key, self._bounds = None, None

    def proximity(self, theta: np.ndarray, q: np.ndarray | None = None) -> Proximity:
        """The measured pairs at ``theta`` (7,) [rad] (cached for the last angles); ``q``
        its configuration when the caller has it (or gave it to :meth:`floor`)."""
        theta = np.asarray(theta, dtype=float)
        key = theta.tobytes()
        if key != self._key or self._prox is None:
            candidates = None
            if key == self._bound_key:
                # floor's bounds there: every pair but these is at least activation away
                q = self._bound_q if q is None else q
                candidates = self._bounds.pairs[self._bound_slack < self.activation]
            elif q is None:
                q = self.to_config(theta)
            self._q = q
            self._prox = self.scene.query(q, self.activation, theta, candidates)
            # the scene's bounds are tighter now; floor's are for other angles or these
            self._bound_key, self._bounds = None, None
            self._key = key
            self._slack = None
            self._least = None
        return self._prox

    def floor(self, theta: np.ndarray, q: np.ndarray) -> float:
        """A lower bound of :meth:`least`'s slack at ``theta`` (7,) [rad] [m]: the least
        slack itself when theta is measured, else without measuring, from the scene's
        slack bounds (:meth:`~..collision_scene.CollisionScene.slack_bounds`) at the
        angles of :class:`_Bounds` less the motion since (-inf for a pair never bounded).
        ``q``: theta's configuration, kept for a measurement there later, which then
        measures only the pairs these bounds leave within ``activation``."""
        key = theta.tobytes()
        if key == self._key and self._prox is not None:
            return self.least(theta)[0]
        if key != self._bound_key:
            slack, rest = self._slack_bounds(theta)
            self._floor = min(float(np.minimum.reduce(slack)), rest) if slack.size else rest
            self._bound_slack = slack
            self._bound_key, self._bound_q = key, q
        return self._floor

    def _slack_bounds(self, theta: np.ndarray) -> tuple[np.ndarray, float]:
        """(slack bounds at ``theta`` (7,) [rad] of the pairs of :attr:`_bounds`, shape
        (k,) [m], and a bound of every other pair's, at least ``activation`` [m]), with
        :attr:`_bounds` made at theta when they do not reach it."""
        b = self._bounds
        if b is not None:
            moved = np.abs(theta - b.angles)
            rest = b.rest - float(self._max_weights @ moved)
            if rest >= self.activation:
                return b.slack - b.weights @ moved, rest
        self._bounds = b = self._bounds_at(theta)
        return b.slack, b.rest

    def _bounds_at(self, theta: np.ndarray) -> _Bounds:
        """The :class:`_Bounds` of the scene's slack bounds at ``theta`` (7,) [rad]."""
        scene = self.scene
        slack = scene.slack_bounds(theta)
        near = slack < self.activation + BOUNDS_SLACK
        pairs = near.nonzero()[0]
        rest = np.fmin.reduce(slack[~near], initial=np.inf)  # NaN: no planning pair
        return _Bounds(
            theta.copy(),
            pairs,
            slack[pairs],
            scene.motion_weights[pairs],
            scene.gradient_weights[pairs],
            float(rest),
        )

    def recorded(self, theta: np.ndarray) -> tuple[float, int]:
        """(least slack [m], its pair) at ``theta`` when it is measured, else
        (:meth:`floor`, -1): a lower bound, which the tracking leaves unmeasured only
        where it is not negative."""
        if theta.tobytes() == self._bound_key:
            return self._floor, -1
        return self.least(theta)

    def least(self, theta: np.ndarray) -> tuple[float, int]:
        """(least slack [m], its pair) among the pairs measured at ``theta`` (7,) [rad],
        or (+inf, -1) when none is (cached with the proximity)."""
        prox = self.proximity(theta)
        if self._least is None:
            n = prox.pair.size
            if n == 0:
                self._least = (float("inf"), -1)
            elif n == 1:
                k = int(prox.pair[0])
                self._least = (float(prox.distance[0]) - float(self.scene.required[k]), k)
            else:
                slack, pairs, _ = self._ordered(theta)
                self._least = (float(slack[0]), int(pairs[0]))
        return self._least

    def _ordered(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(slack per measured pair [m], pair indices, rows into the proximity), least
        slack first (cached with the proximity)."""
        prox = self.proximity(theta)
        if self._slack is None:
            slack = prox.distance - self.scene.required[prox.pair]
            if slack.size > 1:
                order = np.argsort(slack, kind="stable")
                self._slack = (slack[order], prox.pair[order], order)
            else:
                self._slack = (slack, prox.pair, np.zeros(slack.size, dtype=int))
        return self._slack

    def slack(self, step: Step) -> tuple[np.ndarray, np.ndarray]:
        """(slack ``d - d_s`` per measured pair [m], pair indices), least slack first."""
        slack, pairs, _ = self._ordered(step.theta)
        return slack, pairs

    def inequalities(self, step: Step) -> Inequalities:
        """``n_rows`` normalised rows; ``-inf <= 0 dq <= inf`` where no pair is close."""
        n = step.jacobian.shape[1]
        matrix = np.zeros((self.n_rows, n))
        lower = np.full(self.n_rows, -np.inf)
        upper = np.full(self.n_rows, np.inf)
        rows = self.active_rows(step)
        if rows is not None:
            k = rows[1].size
            matrix[:k] = rows[0]
            lower[:k] = rows[1]
        return Inequalities(matrix, lower, upper)

    def active_rows(self, step: Step) -> tuple[np.ndarray, np.ndarray] | None:
        """The first rows of :meth:`inequalities`, those of the closest pairs: (matrix
        (k, 7), lower (k,)), k <= ``n_rows``, each row ``matrix @ dq >= lower`` (no upper
        bound), or ``None`` when no pair is close (every row is filler)."""
        prox = self.proximity(step.theta)
        if not prox.pair.size:
            return None
        slack, _, order = self._ordered(step.theta)
        keep = order[: self.n_rows]
        k = keep.size
        if k == prox.pair.size and (k == 1 or np.array_equal(keep, np.arange(k))):
            sub = prox  # every measured pair, in slack order already
        else:
            sub = Proximity(
                prox.pair[keep],
                prox.distance[keep],
                prox.point_a[keep],
                prox.point_b[keep],
                prox.normal[keep],
            )
        self._place()
        matrix = self.scene.gradients(sub) / self.tol
        return matrix, self._lower(matrix, slack[:k])

    def _place(self) -> None:
        """Put the scene at the measured configuration if it was queried elsewhere since
        (the gradients are read from its placement)."""
        if self.scene.q.tobytes() != self._q.tobytes():
            self.scene.place(self._q)

    def _lower(self, matrix: np.ndarray, slack: np.ndarray) -> np.ndarray:
        """Lower bounds (k,) of the normalised rows ``matrix`` (k, 7) of pairs with
        ``slack`` (k,) [m]: the damper ``-gain (slack / tolerance - 1)``, and a pair deep
        inside pushed out at most half as far as a step within the trust region can move
        it, so the row stays feasible."""
        lower = -self.gain * (slack / self.tol - 1.0)
        if self.max_step is not None:
            reach = 0.5 * self.max_step * np.abs(matrix).sum(axis=1)
            np.minimum(lower, reach, out=lower)
        return lower

    def proves(self, step: Step, dq: np.ndarray) -> bool:
        """True when every row of :meth:`inequalities` at ``step`` holds at the step
        ``dq`` (7,) [rad] (with :data:`PROOF_MARGIN` to spare). Every measured pair is
        proved, those without a row too.

        First without the rows: pair k's gradient has entries of at most
        ``gradient_weights[k]`` (:class:`~..collision_scene.CollisionScene`), so
        ``|g_k dq| <= gradient_weights[k] . |dq|``, which the damper allows while it is
        below ``gain (slack_k - tolerance)``. Where that bound does not suffice, each
        pair's own row (its gradient at the measured witnesses, and its bound as
        :meth:`active_rows` makes it) is evaluated at ``dq``. Before measuring, the
        same gradient bounds are tried with the slack bounds of :meth:`floor` at
        ``step.theta`` (lower than the measured slack, so what they prove the measured
        slack proves too; every pair that can be within ``activation``)."""
        if self._proved_unmeasured(step.theta, dq):
            return True
        prox = self.proximity(step.theta)
        if not prox.pair.size:
            return True
        if prox.pair.size == 1:
            least, k = self.least(step.theta)
            need = float(self.scene.gradient_weights[k] @ np.abs(dq))
            if need <= self.gain * (least - self.tol) - PROOF_MARGIN:
                return True
        else:
            slack, pairs, _ = self._ordered(step.theta)
            need = self.scene.gradient_weights[pairs] @ np.abs(dq)
            if np.all(need <= self.gain * (slack - self.tol) - PROOF_MARGIN):
                return True
        self._place()
        grad = self.scene.gradients(prox)  # rows in the proximity's order
        slack = prox.distance - self.scene.required[prox.pair]
        lower = self._lower(grad / self.tol, slack)
        return bool(np.all((grad @ dq) / self.tol >= lower + PROOF_MARGIN / self.tol))

    def _proved_unmeasured(self, theta: np.ndarray, dq: np.ndarray) -> bool:
        """True when theta is not measured and the gradient bounds prove the step ``dq``
        (7,) [rad] with :meth:`floor`'s slack bounds there: for every pair of its
        :class:`_Bounds` (those that can be within ``activation``, and some that cannot),
        ``gradient_weights[k] . |dq| <= gain (slack - tol)`` less twice
        :data:`PROOF_MARGIN` (the bounds' products round apart from the measured path's)."""
        if theta.tobytes() != self._bound_key:
            return False
        need = self._bounds.gradients @ np.abs(dq)
        allowed = self.gain * (self._bound_slack - self.tol) - 2.0 * PROOF_MARGIN
        return bool(np.logical_and.reduce(need <= allowed))

    def inside(self, step: Step) -> bool:
        """True when a pair at ``step`` is farther inside its margin than the tolerance
        (``violation(step) > tolerance``). Measured as the rows measure (every pair within
        ``activation`` of its margin): a waypoint accepted here starts the next one at the
        same angles, whose rows then need no query of their own."""
        return -self.least(step.theta)[0] > self.tol

    def least_slack(self, step: Step) -> tuple[float, int]:
        """(least slack [m], its pair) at ``step`` among the pairs measured there (every
        pair within ``activation`` of its margin), or (+inf, -1) when none is."""
        return self.least(step.theta)

    def violation(self, step: Step) -> float:
        """``max(d_s - d)`` over the measured pairs [m] (-inf when none is close)."""
        slack, _ = self.slack(step)
        return float(-slack[0]) if slack.size else -np.inf

    def tolerance(self, contact: bool) -> float:
        """[m] (the same in contact and on lifts)."""
        return self.tol
