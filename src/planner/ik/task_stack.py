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
        self._band = (contact.band, path.band, tilt.band, tasks[3].band if self.yaw else 0.0)
        self._step: Step | None = None
        self._out: tuple | None = None

    @staticmethod
    def supports(tasks: Sequence) -> bool:
        """True when ``tasks`` is one of :data:`STACKS` (by name, in order)."""
        return tuple(getattr(t, "name", None) for t in tasks) in STACKS

    def evaluate(self, step: Step) -> tuple[list[float], np.ndarray, np.ndarray]:
        """(errors per task [m or rad], rows A (m, 7), [target, lower, upper] (3, m)).

        Cached for the last step object (a step is immutable).
        """
        if step is self._step and self._out is not None:
            return self._out
        g = step.goal_rotation
        e = ((step.position - step.goal_position) @ g).tolist()
        m = (g.T @ step.rotation).tolist()
        gl, rl = g.tolist(), step.rotation.tolist()
        s_c, s_p, s_t, *s_y = self._scale[bool(step.contact)]
        b_c, b_p, b_t, b_y = self._band
        # errors: contact, in-plane, tilt (and yaw)
        errors = [
            abs(e[2]),
            math.hypot(e[0], e[1]),
            math.acos(min(1.0, max(-1.0, m[2][2]))),
        ]
        t1 = (gl[0][0], gl[1][0], gl[2][0])
        t2 = (gl[0][1], gl[1][1], gl[2][1])
        n = (gl[0][2], gl[1][2], gl[2][2])
        z = (rl[0][2], rl[1][2], rl[2][2])
        zero = (0.0, 0.0, 0.0)
        rows = [
            (*(v * s_c for v in n), *zero),
            (*(v * s_p for v in t1), *zero),
            (*(v * s_p for v in t2), *zero),
            (*zero, *(v * s_t for v in _cross(z, t1))),
            (*zero, *(v * s_t for v in _cross(z, t2))),
        ]
        err = [e[2] * s_c, e[0] * s_p, e[1] * s_p, m[0][2] * s_t, m[1][2] * s_t]
        band = [b_c, b_p, b_p, b_t, b_t]
        if self.yaw:
            errors.append(abs(math.atan2(m[1][0], m[0][0])))
            x = (rl[0][0], rl[1][0], rl[2][0])
            y_goal = (gl[0][1], gl[1][1], gl[2][1])
            rows.append((*zero, *(v * s_y[0] for v in _cross(x, y_goal))))
            err.append(m[1][0] * s_y[0])
            band.append(b_y)
        a = np.array(rows) @ step.jacobian
        bounds = np.array(
            [
                [-v for v in err],
                [-b - v for b, v in zip(band, err, strict=True)],
                [b - v for b, v in zip(band, err, strict=True)],
            ]
        )
        self._step, self._out = step, (errors, a, bounds)
        return self._out


def _cross(u: tuple[float, ...], v: tuple[float, ...]) -> tuple[float, float, float]:
    """u x v of two 3-vectors (tuples of floats)."""
    return (u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0])
