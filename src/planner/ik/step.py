"""One IK step: assemble the QP from the constraints, solve it, check it.

The cost of a step ``dq`` [rad] is
``sum_tasks ||A_t dq - target_t||^2 + damping ||dq||^2 + posture ||theta + dq - center||^2``
(the posture term on joints with limits only), subject to every box, to every
inequality row (collision avoidance: hard rows without a cost term) and, unless the step
is *soft*, to every task band. Tasks are peers: each constraint module gives its rows.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy.linalg.lapack import dposv

from .constraints.base import Box, BoxConstraint, InequalityConstraint, Step, TaskConstraint
from .constraints.joint_limits import JointLimits
from .constraints.velocity_limits import VelocityLimits
from .kinematics import Kinematics
from .params import IKParams
from .qp import QPResult, StepQP
from .task_stack import TaskStack


class StepSolver:
    """Assembles and solves step QPs for fixed task constraints.

    Args:
        kinematics: contact-frame kinematics.
        tasks: the task constraints (their row counts fix the QP's shape).
        params: IK parameters.
        center: posture target, shape (7,) [rad] (mid-range of the limited joints).
        limited: True for joints with position limits, shape (7,).
        inequalities: hard inequality constraints without cost (their row counts are
            fixed too), e.g. :class:`~.constraints.CollisionAvoidance`.
    """

    def __init__(
        self,
        kinematics: Kinematics,
        tasks: Sequence[TaskConstraint],
        params: IKParams,
        center: np.ndarray,
        limited: np.ndarray,
        inequalities: Sequence[InequalityConstraint] = (),
    ) -> None:
        self.kin = kinematics
        self.tasks = tuple(tasks)
        self.inequalities = tuple(inequalities)
        self.params = params
        n = kinematics.model.nv
        self.m_task = sum(t.n_rows for t in self.tasks)
        m = self.m_task + sum(c.n_rows for c in self.inequalities)
        self.qp = StepQP(
            n,
            m,
            eps=params.qp_eps,
            max_iter=params.qp_max_iter,
            residual_tolerance=params.qp_residual_tolerance,
        )
        self._posture = params.posture_weight * np.asarray(limited, dtype=float)
        self._center = np.where(limited, center, 0.0)
        self._h0 = np.diag(params.damping + self._posture)
        self.n = n
        # Work buffers of the assembly (overwritten by every solve).
        # the lower and upper bounds of every row, one buffer (the box part of both is
        # made in one operation)
        self._bounds = np.empty((2, n + m))
        self._lo, self._hi = self._bounds[0], self._bounds[1]
        self._box = self._bounds[:, :n]
        self._reach = np.empty((2, n))  # the velocity box (-reach - moved, reach - moved)
        self._box_lo, self._box_hi = self._lo[:n], self._hi[:n]
        self._reach_lo, self._reach_hi = self._reach[0], self._reach[1]
        #: The last box tuple seen to be (JointLimits, VelocityLimits) (:meth:`_is_standard`).
        self._standard: Sequence[BoxConstraint] | None = None
        self._a = np.empty((m, n))
        self._target = np.empty(m)
        self._full = np.empty(n + m)
        # Per inequality constraint: True while its rows in the buffers are all filler.
        self._filler = [False] * len(self.inequalities)
        #: The tasks evaluated together (:mod:`.task_stack`), or ``None``: one by one.
        self.stack = TaskStack(self.tasks) if TaskStack.supports(self.tasks) else None
        # Views of the buffers that every solve reads (made once).
        mt = n + self.m_task
        r = 0 if self.stack is None else self.stack.n_rows
        self._stack_views = (self._a[:r], self._target[:r], self._bounds[:, n : n + r])
        self._task_views = (self._a[: self.m_task], self._target[: self.m_task])
        self._full_x, self._full_rows = self._full[:n], self._full[n:]
        # (values, lower, upper, violations (2, rows)) of the box and task rows, and of all
        v = np.empty((2, n + m))
        self._task_checks = (
            self._full[:mt],
            self._lo[:mt],
            self._hi[:mt],
            v[0, :mt],
            v[1, :mt],
            v[:, :mt],
        )
        self._full_checks = (self._full, self._lo, self._hi, v[0], v[1], v)
        self._provers = tuple(getattr(c, "proves", None) for c in self.inequalities)
        self._tol = {flag: self.tolerances(flag) for flag in (False, True)}

    def state(
        self,
        theta: np.ndarray,
        q: np.ndarray,
        theta_prev: np.ndarray | None,
        dt: float,
        goal_position: np.ndarray,
        goal_rotation: np.ndarray,
        contact: bool,
    ) -> Step:
        """The step state at ``theta`` (``q`` its configuration) for one goal."""
        p, r, jac = self.kin.evaluate(q)
        return Step(theta, theta_prev, dt, p, r, jac, goal_position, goal_rotation, contact)

    def errors(self, step: Step) -> np.ndarray:
        """Exact errors of every task at ``step``'s pose, shape (n_tasks,) [m or rad]."""
        if self.stack is not None:
            return np.array(self.stack.errors(step))
        return np.array([t.error(step) for t in self.tasks])

    def met(self, step: Step, errors: np.ndarray | None = None) -> bool:
        """True when every task's error at ``step`` is within its tolerance."""
        e = self.errors(step) if errors is None else errors
        return not (e > self._tol[bool(step.contact)]).any()

    def tolerances(self, contact: bool) -> np.ndarray:
        """Tolerances of every task, shape (n_tasks,) [m or rad]."""
        return np.array([t.tolerance(contact) for t in self.tasks])

    def solve(
        self,
        step: Step,
        boxes: Sequence[BoxConstraint],
        extra: Box | None = None,
        soft: bool = False,
    ) -> QPResult:
        """Solve one step QP.

        Args:
            step: the state to linearise at.
            boxes: the box constraints (intersected).
            extra: an additional box (e.g. a trust region) or ``None``.
            soft: drop the task bands (tasks stay in the cost).

        Returns:
            The checked result; ``x`` is clipped into the box, so accepted steps never
            leave the joint limits by the solver's tolerance. When the banded QP fails
            the check, it is solved again soft (the pose check decides afterwards).
        """
        h, minus_g, lo, hi, box_lo, box_hi = self._assemble(step, boxes, extra, inequalities=None)
        a, n = self._a, self.n
        mt = n + self.m_task
        if soft:
            lo[n:mt] = -np.inf  # soft: the task bands go, the inequality rows stay
            hi[n:mt] = np.inf
        # The unconstrained minimiser is the QP's exact answer whenever no box or band
        # binds (the common case on a smooth path): take it when it meets every row.
        # OSQP's first-order answer is only accurate to its eps, and the weak directions
        # of the cost (the arm's redundancy, weighted by the small damping) would carry
        # that inexactness into the joint path as jitter.
        x = _spd_solve(h, minus_g)
        tol = self.qp.residual_tolerance
        finite = math.isfinite(float(x @ x))
        if finite and (not self._provers or self._proved(step, x)):
            # Every inequality row holds at x (proved without writing its rows): the box and
            # band rows decide. The product covers every row, as below (the inequality
            # rows' values are not read).
            self._full_x[:] = x
            np.matmul(a, x, out=self._full_rows)
            if _within(*self._task_checks, tol):
                return QPResult(_clip(x, box_lo, box_hi), True, 0.0, "unconstrained")
        if self.inequalities:
            self._write_inequalities(step, True)
            if finite:
                self._full_x[:] = x
                np.matmul(a, x, out=self._full_rows)
                if _within(*self._full_checks, tol):
                    return QPResult(_clip(x, box_lo, box_hi), True, 0.0, "unconstrained")
        g = -minus_g
        if not soft:
            res = self.qp.solve(h, g, a, lo, hi)
            if res.ok:
                res.x = _clip(res.x, box_lo, box_hi)
                return res
            lo[n:mt] = -np.inf  # soft: the task bands go, the inequality rows stay
            hi[n:mt] = np.inf
        res = self.qp.solve(h, g, a, lo, hi)
        res.x = _clip(res.x, box_lo, box_hi)
        return res

    def _proved(self, step: Step, x: np.ndarray) -> bool:
        """True when every inequality constraint proves that all its rows hold at the
        step ``x`` (its ``proves``; a constraint without that method proves nothing)."""
        for proves in self._provers:
            if proves is None or not proves(step, x):
                return False
        return True

    def newton(
        self, step: Step, boxes: Sequence[BoxConstraint], extra: Box | None = None
    ) -> np.ndarray:
        """The damped Gauss-Newton step of the same cost, projected onto the box [rad].

        Cheaper than a QP (no bands, no inequality rows): the seed's multi-start
        iterations use it.
        """
        h, minus_g, _, _, box_lo, box_hi = self._assemble(step, boxes, extra, inequalities=False)
        return _clip(_spd_solve(h, minus_g), box_lo, box_hi)

    def _assemble(
        self,
        step: Step,
        boxes: Sequence[BoxConstraint],
        extra: Box | None,
        inequalities: bool | None = True,
    ):
        """(H, -g, l, u, box lower, box upper) of the step QP in the work buffers.

        ``inequalities=False`` leaves the inequality rows out (unbounded); ``None`` leaves
        them as they are (:meth:`_write_inequalities` writes them).
        """
        n = self.n
        lo, hi, a, target = self._lo, self._hi, self._a, self._target
        box_lo, box_hi = self._box_lo, self._box_hi
        if boxes is self._standard or self._is_standard(boxes):
            # joint limits then velocity limits (the tracking's boxes): JointLimits.box and
            # VelocityLimits.box made in the buffers, as in the loop below
            np.subtract(boxes[0].bounds, step.theta, out=self._box)
            self._velocity_box(step, boxes[1])
            boxes = ()
        elif not boxes:
            box_lo.fill(-np.inf)
            box_hi.fill(np.inf)
        for i, b in enumerate(boxes):  # none left when they were the standard pair
            if i == 0 and type(b) is JointLimits:
                # the same bounds as JointLimits.box, made in the buffers
                np.subtract(b.bounds, step.theta, out=self._box)
                continue
            if i > 0 and type(b) is VelocityLimits:
                self._velocity_box(step, b)
                continue
            bl, bh = b.box(step)
            if i == 0:
                box_lo[:] = bl
                box_hi[:] = bh
            else:
                np.maximum(box_lo, bl, out=box_lo)
                np.minimum(box_hi, bh, out=box_hi)
        if extra is not None:
            np.maximum(box_lo, extra.lower, out=box_lo)
            np.minimum(box_hi, extra.upper, out=box_hi)
        if self.stack is not None:
            self.stack.fill(step, *self._stack_views)
        else:
            r = 0
            for t in self.tasks:
                rows = t.rows(step)
                k = t.n_rows
                a[r : r + k] = rows.matrix
                target[r : r + k] = rows.target
                lo[n + r : n + r + k] = rows.lower
                hi[n + r : n + r + k] = rows.upper
                r += k
        if inequalities is not None:
            self._write_inequalities(step, inequalities)
        task, task_target = self._task_views
        h = task.T @ task
        h += self._h0
        # -g = A' target - posture (theta - center): the negation of g's difference, exact
        minus_g = task.T @ task_target
        minus_g -= self._posture * (step.theta - self._center)
        return h, minus_g, lo, hi, box_lo, box_hi

    def _velocity_box(self, step: Step, limits: VelocityLimits) -> None:
        """Intersect the box in the buffers with ``limits.box(step)``, made in place (none
        at the first waypoint; ``(-v) dt`` is ``-(v dt)`` exactly)."""
        if step.theta_prev is not None:
            reach = np.multiply(limits.signed, step.dt, out=self._reach)
            np.subtract(reach, step.theta - step.theta_prev, out=reach)
            np.maximum(self._box_lo, self._reach_lo, out=self._box_lo)
            np.minimum(self._box_hi, self._reach_hi, out=self._box_hi)

    def _is_standard(self, boxes: Sequence[BoxConstraint]) -> bool:
        """True when ``boxes`` is (JointLimits, VelocityLimits); a tuple is remembered (it
        cannot change), so that the next call with the same one is told by identity."""
        if len(boxes) == 2 and type(boxes[0]) is JointLimits and type(boxes[1]) is VelocityLimits:
            if isinstance(boxes, tuple):
                self._standard = boxes
            return True
        return False

    def _write_inequalities(self, step: Step, inequalities: bool) -> None:
        """The inequality rows of ``step`` in the work buffers (``False``: unbounded
        filler rows)."""
        n, r = self.n, self.m_task
        lo, hi, a = self._lo, self._hi, self._a
        for i, c in enumerate(self.inequalities if inequalities else ()):
            k = c.n_rows
            active = getattr(c, "active_rows", None)
            if active is None:
                rows = c.inequalities(step)
                a[r : r + k] = rows.matrix
                lo[n + r : n + r + k] = rows.lower
                hi[n + r : n + r + k] = rows.upper
                self._filler[i] = False
            else:
                got = active(step)
                j = 0
                if got is not None:
                    j = got[1].size
                    a[r : r + j] = got[0]
                    lo[n + r : n + r + j] = got[1]
                    hi[n + r : n + r + j] = np.inf
                    self._filler[i] = False
                if not self._filler[i]:
                    # filler rows: 0 dq, unbounded (left so until a row is written)
                    a[r + j : r + k] = 0.0
                    lo[n + r + j : n + r + k] = -np.inf
                    hi[n + r + j : n + r + k] = np.inf
                    self._filler[i] = got is None
            r += k
        if not inequalities and not all(self._filler):
            a[r:] = 0.0
            lo[n + r :] = -np.inf
            hi[n + r :] = np.inf
            self._filler = [True] * len(self.inequalities)


def _within(
    values: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    below: np.ndarray,
    above: np.ndarray,
    both: np.ndarray,
    tol: float,
) -> bool:
    """True when ``lower - tol <= values <= upper + tol`` in every row, and every value is
    a number (NaN fails). ``below`` and ``above`` are the two rows of the work buffer
    ``both`` (2, rows): how far each value is below its lower bound and above its upper
    (three operations and one reduction, instead of two of each)."""
    np.subtract(lower, values, out=below)
    np.subtract(values, upper, out=above)
    return bool(np.maximum.reduce(both, axis=None) <= tol)


def _clip(x: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """``x`` clipped into ``[lower, upper]`` (as ``np.clip``, with two ufunc calls)."""
    return np.minimum(np.maximum(x, lower), upper)


def _spd_solve(h: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``h^-1 b`` for the symmetric positive definite (damped) cost Hessian ``h`` (n, n)
    (LAPACK's Cholesky solve, ``dposv``; LU when the factorisation fails)."""
    _, x, info = dposv(h, b)
    return x if info == 0 else np.linalg.solve(h, b)
