"""The task constraints of a step evaluated together: errors and rows from one pose.

The tracking's tasks (:class:`~.constraints.SurfaceContact`, :class:`~.constraints.
PathTracking`, :class:`~.constraints.ToolTilt` and, for uni-directional tools,
:class:`~.constraints.WorkingDirection`) all read the same few numbers of a step: the
offset ``d = p - p*`` [m] in the goal's axes (``e = G' d``, shape (3,)), the goal's axes
against the current ones (``M = G' R``, shape (3, 3)) and the Jacobian ``J`` (6, 7).
Their rows are ``B J`` with a (m, 6) matrix ``B`` made from ``G``, ``R`` and the
tolerances. Made here in one pass (a handful of small array operations instead of some
forty), with the same definitions as each constraint's own ``rows`` / ``error``, which
stay the reference (a test holds the two to rounding).

Rows (normalised by the tolerance, as the constraints'): ``n' J_lin / tol`` (contact),
``t_i' J_lin / tol`` (path, i = 1, 2), ``(z x t_i)' J_ang / sin(tol)`` (tilt, since
``-(t_i' skew(z)) = (z x t_i)'``), ``(x x y*)' J_ang / sin(tol)`` (yaw).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .constraints.base import Step

#: The task lists a stack evaluates, by constraint name, in row order.
STACKS = (
    ("surface_contact", "path_tracking", "tool_tilt"),
    ("surface_contact", "path_tracking", "tool_tilt", "working_direction"),
)


class TaskStack:
    """Errors and rows of the standard task list at a step (see the module docstring).

    Args:
        tasks: the task constraints, one of :data:`STACKS` by name (:meth:`supports`).
    """

    def __init__(self, tasks: Sequence) -> None:
        if not self.supports(tasks):
            raise ValueError(f"no task stack for {[t.name for t in tasks]}")
        self.yaw = len(tasks) == 4
        self.n_rows = 6 if self.yaw else 5
        contact, path, tilt = tasks[0], tasks[1], tasks[2]
        self._scale = {}
        for flag in (False, True):
            tol = [contact.tolerance(flag), path.tolerance(flag), math.sin(tilt.tolerance(flag))]
            if self.yaw:
                tol.append(math.sin(tasks[3].tolerance(flag)))
            self._scale[flag] = tuple(1.0 / v for v in tol)
        band = [contact.band, path.band, path.band, tilt.band, tilt.band]
        if self.yaw:
            band.append(tasks[3].band)
        # (-band, band) per row, shape (2, m): the rows' bounds are these less the errors
        self._bands = np.array([[-b for b in band], band])
        self._b = np.empty((self.n_rows, 6))  # the rows B of the Jacobian (fill's buffer)
        self._b_rows = self._b.reshape(-1)  # the same buffer, row after row (a view)
        self._step: Step | None = None
        self._g: list[list[float]] = []  # the last pose's goal rotation and rotation
        self._r: list[list[float]] = []
        self._out: tuple | None = None
        self._e: list[float] = []
        self._m: tuple[float, float, float] = (0.0, 0.0, 0.0)
        self._errors: list[float] = []

    @staticmethod
    def supports(tasks: Sequence) -> bool:
        """True when ``tasks`` is one of :data:`STACKS` (by name, in order)."""
        return tuple(getattr(t, "name", None) for t in tasks) in STACKS

    def errors(self, step: Step) -> list[float]:
        """The exact error of each task at ``step`` [m or rad] (cached for the last step)."""
        if step is not self._step:
            self._pose(step)
        return self._errors

    def evaluate(self, step: Step) -> tuple[list[float], np.ndarray, np.ndarray]:
        """(errors per task [m or rad], rows A (m, 7), [target, lower, upper] (3, m)).

        Cached for the last step object (a step is immutable).
        """
        if step is not self._step:
            self._pose(step)
        if self._out is None:
            self._out = (self._errors, *self._rows(step))
        return self._out

    def _pose(self, step: Step) -> None:
        """The goal-frame numbers of ``step`` and its errors (the rows are made lazily).

        In Python floats: the handful of products the errors and rows read (``e = G' d``
        and five entries of ``M = G' R``) cost less so than two small matrix products.
        """
        g = step.goal_rotation.tolist()
        (g00, g01, g02), (g10, g11, g12), (g20, g21, g22) = g
        r = step.rotation.tolist()
        (r00, _, r02), (r10, _, r12), (r20, _, r22) = r
        p0, p1, p2 = step.position.tolist()
        q0, q1, q2 = step.goal_position.tolist()
        d0, d1, d2 = p0 - q0, p1 - q1, p2 - q2
        e = [
            d0 * g00 + d1 * g10 + d2 * g20,
            d0 * g01 + d1 * g11 + d2 * g21,
            d0 * g02 + d1 * g12 + d2 * g22,
        ]
        # M[i][j] = G[:, i] . R[:, j], the entries read: M00, M02, M10, M12, M22
        m00 = g00 * r00 + g10 * r10 + g20 * r20
        m02 = g00 * r02 + g10 * r12 + g20 * r22
        m10 = g01 * r00 + g11 * r10 + g21 * r20
        m12 = g01 * r02 + g11 * r12 + g21 * r22
        m22 = g02 * r02 + g12 * r12 + g22 * r22
        errors = [abs(e[2]), math.hypot(e[0], e[1]), math.acos(min(1.0, max(-1.0, m22)))]
        if self.yaw:
            errors.append(abs(math.atan2(m10, m00)))
        self._step, self._out = step, None
        self._e, self._m, self._g, self._r = e, (m02, m10, m12), g, r
        self._errors = errors

    def fill(self, step: Step, a: np.ndarray, target: np.ndarray, bounds: np.ndarray) -> None:
        """Write the rows of ``step`` in place: ``a`` (m, 7), ``target`` (m,) and
        ``bounds`` (2, m), lower then upper (the values :meth:`evaluate` gives, without its
        arrays; the same floating-point operations)."""
        if step is not self._step:
            self._pose(step)
        rows, err = self._parts(step)
        b = self._b
        self._b_rows[:] = rows  # B (m, 6), written in its buffer (no new array)
        np.matmul(b, step.jacobian, out=a)
        e = np.array(err)
        np.negative(e, out=target)
        np.subtract(self._bands, e, out=bounds)

    def _rows(self, step: Step) -> tuple[np.ndarray, np.ndarray]:
        """(rows A (m, 7), [target, lower, upper] (3, m)) at the last :meth:`_pose`."""
        rows, err = self._parts(step)
        a = np.array(rows).reshape(-1, 6) @ step.jacobian
        e = np.array(err)
        return a, np.vstack([-e, self._bands - e])

    def _parts(self, step: Step) -> tuple[list[float], list[float]]:
        """(rows B (m, 6) of the Jacobian, row after row in one list, normalised errors
        (m,)) at the last :meth:`_pose` (the rows are ``B J``; their bands are
        :attr:`_bands`)."""
        e, (m02, m10, m12) = self._e, self._m
        (g0, g1, g2), r = self._g, self._r
        s_c, s_p, s_t, *s_y = self._scale[bool(step.contact)]
        # goal axes t1, t2, n and the current z (and x) axis, as floats
        t1x, t1y, t1z = g0[0], g1[0], g2[0]
        t2x, t2y, t2z = g0[1], g1[1], g2[1]
        zx, zy, zz = r[0][2], r[1][2], r[2][2]
        rows = [
            *(g0[2] * s_c, g1[2] * s_c, g2[2] * s_c, 0.0, 0.0, 0.0),
            *(t1x * s_p, t1y * s_p, t1z * s_p, 0.0, 0.0, 0.0),
            *(t2x * s_p, t2y * s_p, t2z * s_p, 0.0, 0.0, 0.0),
            # z x t_i
            *(0.0, 0.0, 0.0),
            *(
                (zy * t1z - zz * t1y) * s_t,
                (zz * t1x - zx * t1z) * s_t,
                (zx * t1y - zy * t1x) * s_t,
            ),
            *(0.0, 0.0, 0.0),
            *(
                (zy * t2z - zz * t2y) * s_t,
                (zz * t2x - zx * t2z) * s_t,
                (zx * t2y - zy * t2x) * s_t,
            ),
        ]
        err = [e[2] * s_c, e[0] * s_p, e[1] * s_p, m02 * s_t, m12 * s_t]
        if self.yaw:
            s = s_y[0]
            xx, xy, xz = r[0][0], r[1][0], r[2][0]
            # x x y* (y* = t2)
            rows += (0.0, 0.0, 0.0)
            rows += (
                (xy * t2z - xz * t2y) * s,
                (xz * t2x - xx * t2z) * s,
                (xx * t2y - xy * t2x) * s,
            )
            err.append(m10 * s)
        return rows, err
