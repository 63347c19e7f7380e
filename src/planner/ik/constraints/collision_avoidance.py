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
"""

from __future__ import annotations

import numpy as np

from ..collision_scene import CollisionScene, Proximity
from .base import Inequalities, Step

#: What a proof (:meth:`CollisionAvoidance.proves`) keeps to spare [m]: more than the
#: rounding of the rows' values (1e-15 m), far below the 1e-3 of a tolerance the step's
#: check lets a row miss by.
PROOF_MARGIN = 1e-12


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

    def reset(self) -> None:
        """Forget the cached measurement (after the scene's required distances changed)."""
        self._key, self._prox, self._slack, self._least = None, None, None, None

    def proximity(self, theta: np.ndarray, q: np.ndarray | None = None) -> Proximity:
        """The measured pairs at ``theta`` (7,) [rad] (cached for the last angles); ``q``
        its configuration when the caller has it."""
        theta = np.asarray(theta, dtype=float)
        key = theta.tobytes()
        if key != self._key or self._prox is None:
            self._q = self.to_config(theta) if q is None else q
            self._prox = self.scene.query(self._q, self.activation, theta)
            self._key = key
            self._slack = None
            self._least = None
        return self._prox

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
        :meth:`active_rows` makes it) is evaluated at ``dq``."""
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
