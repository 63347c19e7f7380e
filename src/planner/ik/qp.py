"""The step QP on OSQP, set up once and updated in place for every step.

The QP variable is the joint step ``dq``, shape (n,) [rad]. Its constraint matrix has a
fixed pattern: an identity block (the intersected joint and velocity boxes) on top of
``m`` dense task rows. Every step updates the values of P, q, A, l and u; OSQP warm
starts from the previous solution. After each solve the result is checked here against
``l <= A x <= u`` (the solver's status alone is never trusted).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import osqp
import scipy.sparse as sp


class QPResult:
    """One solve's answer.

    Attributes:
        x: the step, shape (n,) [rad].
        ok: True when ``x`` is finite and meets ``l <= A x <= u`` within the tolerance.
        residual: the largest violation of ``l <= A x <= u`` (normalised / rad).
        status: OSQP's status text (diagnostics only).
    """

    __slots__ = ("x", "ok", "residual", "status")

    def __init__(self, x: np.ndarray, ok: bool, residual: float, status: str) -> None:
        self.x, self.ok, self.residual, self.status = x, ok, residual, status


class _Pattern(NamedTuple):
    p_rows: np.ndarray
    p_cols: np.ndarray


class StepQP:
    """min 1/2 dq' H dq + g' dq  s.t.  box_lo <= dq <= box_hi, lo <= A_task dq <= hi.

    Args:
        n: number of joints.
        m: number of task rows.
        eps: OSQP absolute and relative tolerance.
        max_iter: OSQP iteration cap.
        residual_tolerance: accepted violation of the constraints by our own check.
    """

    def __init__(
        self, n: int, m: int, *, eps: float, max_iter: int, residual_tolerance: float
    ) -> None:
        self.n, self.m = n, m
        self.residual_tolerance = residual_tolerance
        cols = np.concatenate([np.full(j + 1, j) for j in range(n)])
        rows = np.concatenate([np.arange(j + 1) for j in range(n)])
        self._pattern = _Pattern(rows, cols)
        p_indptr = np.concatenate([[0], np.cumsum(np.arange(1, n + 1))])
        P = sp.csc_matrix((np.where(rows == cols, 1.0, 0.0), rows, p_indptr), shape=(n, n))
        a_indices = np.concatenate([np.concatenate([[j], np.arange(n, n + m)]) for j in range(n)])
        a_indptr = np.arange(n + 1) * (m + 1)
        A = sp.csc_matrix((np.ones(a_indices.size), a_indices, a_indptr), shape=(n + m, n))
        self._ax = np.ones((m + 1, n), order="F")  # row 0: the identity block's ones
        self.solver = osqp.OSQP()
        self.solver.setup(
            P,
            np.zeros(n),
            A,
            -np.ones(n + m),
            np.ones(n + m),
            eps_abs=eps,
            eps_rel=eps,
            max_iter=max_iter,
            verbose=False,
            polishing=False,
            warm_starting=True,
        )
        self._solved = osqp.SolverStatus.OSQP_SOLVED

    def solve(
        self, H: np.ndarray, g: np.ndarray, A: np.ndarray, lo: np.ndarray, hi: np.ndarray
    ) -> QPResult:
        """Solve with box rows ``lo[:n] <= dq <= hi[:n]`` and task rows ``A`` (m, n).

        Shapes: H (n, n) symmetric, g (n,), A (m, n), lo / hi (n + m,).
        """
        s = self.solver
        self._ax[1:] = A
        s.update(
            Px=H[self._pattern.p_rows, self._pattern.p_cols],
            Ax=self._ax.ravel(order="F"),
            q=g,
            l=lo,
            u=hi,
        )
        res = s.solve(raise_error=False)
        x = res.x
        if not np.all(np.isfinite(x)):
            return QPResult(np.zeros(self.n), False, np.inf, str(res.info.status))
        n = self.n
        ax = A @ x
        viol = float(
            max(
                np.max(lo[:n] - x),
                np.max(x - hi[:n]),
                np.max(lo[n:] - ax),
                np.max(ax - hi[n:]),
                0.0,
            )
        )
        return QPResult(x, viol <= self.residual_tolerance, viol, str(res.info.status))
