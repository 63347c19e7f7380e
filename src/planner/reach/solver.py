"""Point IK for the reach map: can the contact frame be placed at one surface point?

Notation: ``theta`` unwrapped joint angles, shape (7,) [rad]; ``q`` the reduced model's
configuration, shape (nq,); ``n`` the surface normal (unit, world); ``J`` the contact
frame's 6x7 Jacobian (LOCAL_WORLD_ALIGNED).

The task is the contact point at the goal and the contact z axis along ``n``; the yaw
about ``n`` is free (5 task rows: position, and the two components of ``z x n`` in the
surface plane) or fixed to a given x axis (6 rows: position and ``log3(R_goal R')``).
Steps are damped least squares with a null-space pull of the limited joints to mid-range;
the iterate is clipped into the limits less the planner's position margin, so a converged
solution is within them by construction.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..errors import InvalidConfig
from ..ik.kinematics import JACOBIAN_FRAME
from ..robot import RobotModel, _pose_se3
from ..validation import require_positive


def _linalg_solve() -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """``np.linalg.solve`` for a square system with a matrix right-hand side: numpy's own
    LAPACK gufunc called directly (the same gesv, the same numbers) where this numpy
    exposes it, skipping the wrapper's checks (a few us per call, most of a small
    Newton step's overhead); else ``np.linalg.solve`` itself. The point IK's systems are
    positive definite (damped normal equations), never singular."""
    try:
        from numpy.linalg import _umath_linalg

        gufunc = _umath_linalg.solve
        probe = np.array([[2.0, 1.0], [1.0, 3.0]]), np.array([[1.0, 0.0], [0.0, 1.0]])
        if np.array_equal(gufunc(*probe, signature="dd->d"), np.linalg.solve(*probe)):
            return functools.partial(gufunc, signature="dd->d")
    except (ImportError, AttributeError, TypeError, ValueError):
        pass
    return np.linalg.solve


_solve = _linalg_solve()


def _linalg_det() -> Callable[[np.ndarray], float]:
    """``np.linalg.det`` of a real square matrix: numpy's LAPACK gufunc called directly
    where this numpy exposes it (the same numbers, without the wrapper's checks), else
    ``np.linalg.det`` itself."""
    try:
        from numpy.linalg import _umath_linalg

        gufunc = _umath_linalg.det
        probe = np.array([[2.0, 1.0], [1.0, 3.0]])
        if gufunc(probe, signature="d->d") == np.linalg.det(probe):
            return functools.partial(gufunc, signature="d->d")
    except (ImportError, AttributeError, TypeError, ValueError):
        pass
    return np.linalg.det


_det = _linalg_det()


@dataclass(frozen=True)
class PointParams:
    """Tolerances and settings of the point IK.

    Attributes:
        position_tolerance: contact-point error accepted [m]. 0.1 mm: five times tighter
            than the planner's contact tolerance, so the planner's IK agrees.
        tilt_tolerance: angle of the contact z axis from the normal accepted [rad].
            1 mrad: about 17x tighter than the planner's 1 deg.
        yaw_tolerance: angle of the contact x axis from a fixed working direction [rad].
        damping: Levenberg damping of the 5x5 / 6x6 system [m^2]. Small against a
            well-conditioned arm, enough to cross singularities.
        error_damping: Levenberg-Marquardt damping per squared task error [-] (Sugihara's
            rule, lambda = error_damping * |e|^2): far from the goal the step shortens, so
            an unreachable goal settles at its closest approach instead of oscillating.
        angular_scale: length that makes the angular rows comparable to the position rows
            [m/rad]. 0.1 m: the tool's size.
        posture_gain: fraction of the distance to mid-range the null-space step removes
            per iteration [-].
        step_limit: largest joint change per iteration [rad]; keeps linearisation valid.
        stall_step: a start whose step (after clipping) is shorter than this has stalled
            at a limit or at the closest approach, and is abandoned [rad].
        progress, patience: a start is abandoned after ``patience`` iterations in a row
            that do not shrink the squared task error below ``progress`` times its best:
            it is stuck at a closest approach or circling one.
        neighbour_iterations: iterations from a neighbour's solution (warm).
        cold_iterations: iterations from a cold start (rest, random).
        cold_starts: random starts tried when the warm starts fail.
        limit_starts: further random starts tried where every start so far failed but the
            pose is reached with the limits ignored (a ``joint_limit`` verdict) or within
            them only in collision (a ``collision`` verdict): another branch may be within
            the limits, or clear. 24: measured against a 32-start IK on 20 random
            surfaces, 6 cold starts alone left 1.0 % of the unreachable verdicts false,
            all of them ``joint_limit``, and 1.8 %, all ``collision``, once the map held
            the planner's collision margins (``scripts/reach_agreement.py``).
        rng_seed: seed of the random starts (determinism).
        position_margin: margin inside the position limits [rad]; ``None``: the robot's.
    """

    position_tolerance: float = 1.0e-4
    tilt_tolerance: float = 1.0e-3
    yaw_tolerance: float = 1.0e-3
    damping: float = 1.0e-6
    error_damping: float = 1.0
    angular_scale: float = 0.1
    posture_gain: float = 0.05
    step_limit: float = 0.4
    stall_step: float = 1.0e-4
    progress: float = 0.98
    patience: int = 5
    neighbour_iterations: int = 12
    cold_iterations: int = 40
    cold_starts: int = 6
    limit_starts: int = 24
    rng_seed: int = 0
    position_margin: float | None = None

    def __post_init__(self) -> None:
        require_positive(
            self,
            (
                "position_tolerance",
                "tilt_tolerance",
                "yaw_tolerance",
                "angular_scale",
                "step_limit",
            ),
        )
        for name in ("neighbour_iterations", "cold_iterations"):
            if int(getattr(self, name)) < 1:
                raise InvalidConfig("must be >= 1", field=name)
        if min(self.cold_starts, self.limit_starts, self.damping, self.posture_gain) < 0:
            raise InvalidConfig("cold_starts, limit_starts, damping and posture_gain must be >= 0")


@dataclass(frozen=True)
class PointSolution:
    """Outcome of one point IK.

    Attributes:
        theta: last iterate, shape (7,) [rad].
        converged: every task tolerance holds.
        position_error: contact-point error [m]; tilt: z-axis angle from the normal [rad].
        iterations: iterations spent.
        jacobian: the contact Jacobian at ``theta``, shape (6, 7), when converged (else
            ``None``): what :meth:`PointSolver.manipulability` computes, already at hand.
    """

    theta: np.ndarray
    converged: bool
    position_error: float
    tilt: float
    iterations: int
    jacobian: np.ndarray | None = None


class PointSolver:
    """Damped-Newton placement of the contact frame, with limits and null-space posture.

    Args:
        robot: the robot model.
        offset: contact-frame pose in the gripper frame, shape (7,) [m, quaternion xyzw].
        params: tolerances and settings.
    """

    def __init__(self, robot: RobotModel, offset: np.ndarray, params: PointParams) -> None:
        self.robot = robot
        self.params = params
        self.model, self.fid = robot.contact_model(np.asarray(offset, dtype=float))
        self.data = self.model.createData()
        self.neutral = pin.neutral(self.model)
        margin = robot.position_margin if params.position_margin is None else params.position_margin
        self.margin = float(margin)
        self.limited = ~np.asarray(robot.continuous)
        self.lo = np.where(self.limited, robot.lower + margin, -np.inf)
        self.hi = np.where(self.limited, robot.upper - margin, np.inf)
        self.mid = np.where(
            self.limited, 0.5 * (np.nan_to_num(robot.lower) + np.nan_to_num(robot.upper)), 0.0
        )
        half = 0.5 * np.where(self.limited, robot.upper - robot.lower, 1.0)
        self.posture_w = np.where(self.limited, 1.0 / half**2, 0.0)
        self.local = _pose_se3(np.asarray(offset, dtype=float))
        self._eye = {n: np.eye(n) for n in (5, 6)}
        self._damp = {n: params.damping * self._eye[n] for n in (5, 6)}
        self._cos_tol = math.cos(params.tilt_tolerance)
        self._posture = (params.posture_gain * 0.25) * self.posture_w

    def config(self, theta: np.ndarray) -> np.ndarray:
        """Unwrapped angles, shape (7,) -> q, shape (nq,)."""
        return pin.integrate(self.model, self.neutral, theta)

    def solve(
        self,
        theta0: np.ndarray,
        goal: np.ndarray,
        normal: np.ndarray,
        basis: np.ndarray,
        x_axis: np.ndarray | None,
        iterations: int,
        clip: bool = True,
    ) -> PointSolution:
        """Newton from ``theta0`` to the goal.

        Args:
            theta0: start, shape (7,) [rad].
            goal: contact-point goal in the world, shape (3,) [m].
            normal: surface normal, shape (3,); basis: two in-plane unit vectors, (2, 3).
            x_axis: working direction (unit, in the plane), shape (3,), or ``None`` (free yaw).
            iterations: iteration budget.
            clip: keep the iterate inside the limits less the margin.
        """
        p = self.params
        lo, hi = self.lo, self.hi
        theta = np.minimum(np.maximum(theta0, lo), hi) if clip else np.array(theta0, dtype=float)
        t1, t2 = basis[0], basis[1]
        goal_rot = None
        if x_axis is not None:
            goal_rot = np.column_stack([x_axis, np.cross(normal, x_axis), normal])
        scale = p.angular_scale
        n_rows = 5 if goal_rot is None else 6
        eye, damp = self._eye[n_rows], self._damp[n_rows]
        e = np.empty(n_rows)
        rows = np.empty((n_rows, theta.size))
        pos_err = tilt = math.inf
        cos_tol = self._cos_tol
        model, data, fid, neutral = self.model, self.data, self.fid, self.neutral
        mid, posture = self.mid, self._posture
        rhs = np.empty((n_rows, 2))
        best, since_best = math.inf, 0
        tol_pos, tol_yaw2 = p.position_tolerance, p.yaw_tolerance**2
        step_limit, stall, patience = p.step_limit, p.stall_step, p.patience
        progress, error_damping = p.progress, p.error_damping
        integrate, jacobian, frame = pin.integrate, pin.computeFrameJacobian, JACOBIAN_FRAME
        sqrt, log3 = math.sqrt, pin.log3
        minimum, maximum = np.minimum, np.maximum
        for it in range(iterations + 1):
            jac = jacobian(model, data, integrate(model, neutral, theta), fid, frame)
            pose = data.oMf[fid]
            rot = pose.rotation
            e[:3] = goal - pose.translation
            z = rot[:, 2]
            head = e[:3]
            pos_err = sqrt(float(head @ head))
            cos_tilt = float(z @ normal)
            if goal_rot is None:
                if pos_err <= tol_pos and cos_tilt >= cos_tol:
                    tilt = math.acos(max(-1.0, min(1.0, cos_tilt)))
                    return PointSolution(theta, True, pos_err, tilt, it, jac)
                # (z x n) in the plane basis: (z x n).t1 = z.t2, (z x n).t2 = -z.t1.
                e[3] = scale * float(z @ t2)
                e[4] = -scale * float(z @ t1)
            else:
                w = log3(goal_rot @ rot.T)
                if pos_err <= tol_pos and cos_tilt >= cos_tol and float(w @ w) <= tol_yaw2:
                    tilt = math.acos(max(-1.0, min(1.0, cos_tilt)))
                    return PointSolution(theta, True, pos_err, tilt, it, jac)
                e[3:] = scale * w
            size = float(e @ e)
            if size < progress * best:
                best, since_best = size, 0
            else:
                since_best += 1
            if it == iterations or since_best > patience:
                break
            if goal_rot is None:
                rows[3:] = scale * (basis @ jac[3:])
            else:
                rows[3:] = scale * jac[3:]
            rows[:3] = jac[:3]
            grad = (mid - theta) * posture
            rhs[:, 0] = e
            rhs[:, 1] = rows @ grad
            lm = error_damping * size
            sol = _solve(rows @ rows.T + damp + lm * eye, rhs)
            # Task step plus the posture gradient projected on the null space (I - J+ J).
            dq = rows.T @ (sol[:, 0] - sol[:, 1]) + grad
            # the largest |dq_i|: exact, as numpy's max of the absolute values
            big = max(map(abs, dq.tolist()))
            if big > step_limit:
                dq *= step_limit / big
            new = theta + dq
            if clip:
                minimum(maximum(new, lo, out=new), hi, out=new)
            if max(map(abs, (new - theta).tolist())) < stall:
                break
            theta = new
        tilt = math.acos(max(-1.0, min(1.0, cos_tilt)))
        return PointSolution(theta, False, pos_err, tilt, it, None)

    def jacobian(self, theta: np.ndarray) -> np.ndarray:
        """Contact-frame Jacobian at theta, shape (6, 7)."""
        q = pin.integrate(self.model, self.neutral, theta)
        return pin.computeFrameJacobian(self.model, self.data, q, self.fid, JACOBIAN_FRAME)

    def margin_of(self, theta: np.ndarray) -> float:
        """Smallest distance of a limited joint to its nearer position limit [rad]."""
        t = theta[self.limited]
        lo, hi = self.robot.lower[self.limited], self.robot.upper[self.limited]
        return float(np.min(np.minimum(t - lo, hi - t)))

    def margins_of(self, thetas: np.ndarray) -> np.ndarray:
        """:meth:`margin_of` of each row of ``thetas``, shape (M, 7) -> (M,) [rad]."""
        t = thetas[:, self.limited]
        lo, hi = self.robot.lower[self.limited], self.robot.upper[self.limited]
        return np.min(np.minimum(t - lo, hi - t), axis=1)

    def manipulability(self, theta: np.ndarray, jac: np.ndarray | None = None) -> float:
        """sqrt(det(J J')) of the 6x7 contact Jacobian at theta (``jac``: that Jacobian,
        when already computed)."""
        if jac is None:
            jac = self.jacobian(theta)
        return math.sqrt(max(float(_det(jac @ jac.T)), 0.0))

    def manipulabilities(self, jacobians: np.ndarray) -> np.ndarray:
        """:meth:`manipulability` of each contact Jacobian, shape (M, 6, 7) -> (M,)."""
        det = np.linalg.det(np.matmul(jacobians, jacobians.transpose(0, 2, 1)))
        return np.sqrt(np.maximum(det, 0.0))

    def wrist_offset(self) -> np.ndarray | None:
        """Position of the wrist-flex joint's origin (the last-but-one joint) in the contact
        frame, shape (3,) [m], when it is the same in every configuration (a wrist whose
        last two axes meet, as the PR2's); else ``None``."""
        rng = np.random.default_rng(self.params.rng_seed)
        last = self.model.njoints - 2
        found = []
        for _ in range(4):
            theta = np.where(self.limited, np.nan_to_num(self.robot.lower), -math.pi)
            theta = theta + rng.random(theta.size) * np.where(
                self.limited, np.nan_to_num(self.robot.upper - self.robot.lower), 2 * math.pi
            )
            q = self.config(theta)
            pin.framesForwardKinematics(self.model, self.data, q)
            found.append(
                (self.data.oMf[self.fid].inverse() * self.data.oMi[last]).translation.copy()
            )
        found = np.array(found)
        if float(np.max(np.ptp(found, axis=0))) > 1e-9:
            return None
        return found[0]
