"""Optional refinement: a CasADi NLP that smooths each stroke's joint path.

The tracking QP (:mod:`.tracking`) resolves the arm's redundancy waypoint by waypoint
(damping, a posture pull), so the joint path it returns may bend more than the surface
path needs. Per contact run of ``K`` waypoints, with the joint angles ``X`` (7, K) [rad]
as variables, this solves (IPOPT)::

    min  sum_k ||X_{k+1} - 2 X_k + X_{k-1}||^2  +  regularization * ||X - X_ik||^2
    s.t. |n_k . (p(X_k) - p*_k)|      <= band * contact_tolerance
         |t_ik . (p(X_k) - p*_k)|     <= band * path_tolerance / sqrt(2)   (i = 1, 2)
         |t_ik . z(X_k)|              <= band * sin(tilt_tolerance) / sqrt(2)
         |t_2k . x(X_k)|              <= band * sin(yaw_tolerance)   (uni-directional)
         lower + margin <= X_k <= upper - margin,   X_0 and X_{K-1} fixed

(``p``, ``x``, ``z``: the contact point and frame axes by the symbolic kinematics of
:mod:`.symbolic`; ``n_k, t_1k, t_2k``: the waypoint's normal and surface axes;
``band``: the IK's ``band_fraction``). The objective is the joint path's squared second
difference, its acceleration along the path up to the (near uniform) waypoint spacing.

Every smoothed run is checked again with the tracking's own exact errors and limits;
a run that fails (or whose solve fails) keeps its tracked angles, and the report says so.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import casadi as ca
import numpy as np

from ..errors import InvalidConfig
from ..path import SurfacePath
from ..robot import RobotModel
from ..validation import require_in_ranges, require_positive
from .kinematics import quaternions_to_rotations
from .params import IKParams
from .result import IKResult, TaskErrors
from .symbolic import build_chain

#: Ranges of the smoothing NLP's settings [unit of the field]: IPOPT iterations up to
#: 50x the default per run, a tolerance no finer than 1e-14 (IPOPT's floor in doubles)
#: and no coarser than 1 rad^2, the regularization within 1e6 of its default.
SMOOTHING_RANGES = {
    "max_iter": (1, 10_000),
    "tolerance": (1e-14, 1.0),
    "regularization": (1e-9, 1e3),
}


@dataclass(frozen=True)
class SmoothingParams:
    """Settings of the smoothing NLP.

    Attributes:
        regularization: weight of ``||X - X_ik||^2`` against the second differences
            [-]; 1e-3 keeps the problem strictly convex in the arm's redundant directions
            without pulling the solution back to the tracked path.
        max_iter: IPOPT iteration cap per run.
        tolerance: IPOPT ``tol`` (the objective is in rad^2).
        min_waypoints: runs shorter than this are left as tracked (no second difference
            to lower).
    """

    regularization: float = 1e-3
    max_iter: int = 200
    tolerance: float = 1e-8
    min_waypoints: int = 5

    def __post_init__(self) -> None:
        require_positive(self, ("regularization", "tolerance"), field_prefix="smoothing.")
        for name in ("max_iter", "min_waypoints"):
            if int(getattr(self, name)) < 1:
                raise InvalidConfig("must be >= 1", field=f"smoothing.{name}")
        require_in_ranges(self, SMOOTHING_RANGES, field_prefix="smoothing.")  # bounded work


@dataclass(frozen=True)
class SmoothingResult:
    """The smoothed IK result and what the smoothing did.

    Attributes:
        ik: the IK result with smoothed stroke angles and their exact errors.
        report: per run: first and last waypoint, ``accepted``, IPOPT's status, the
            squared second difference before and after [rad^2] (deterministic: no times).
    """

    ik: IKResult
    report: list[dict[str, Any]] = field(default_factory=list)


def second_difference(x: np.ndarray) -> float:
    """Sum of squared second differences of the rows of ``x`` (K, n) [rad^2]."""
    if len(x) < 3:
        return 0.0
    return float(np.sum(np.diff(x, n=2, axis=0) ** 2))


class _RunNLP:
    """The NLP of one contact run (see the module docstring)."""

    def __init__(
        self,
        chain,
        goal_p: np.ndarray,
        goal_r: np.ndarray,
        x0: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
        uni: bool,
        ik: IKParams,
        params: SmoothingParams,
    ) -> None:
        k, n = x0.shape
        x = ca.MX.sym("x", n, k)
        p, r = chain.fk.map(k)(x)  # p (3, K); r (3, 3K): the K rotations side by side
        r = ca.reshape(r, 9, k)  # column-major: rows 0-2 x axis, 3-5 y, 6-8 z
        axis_x, axis_z = r[0:3, :], r[6:9, :]
        d = p - ca.DM(goal_p.T)
        t1, t2, normal = (ca.DM(goal_r[:, :, i].T) for i in range(3))
        band = ik.band_fraction
        rows = [
            (ca.sum1(normal * d), band * ik.contact_tolerance),
            (ca.sum1(t1 * d), band * ik.path_tolerance / math.sqrt(2.0)),
            (ca.sum1(t2 * d), band * ik.path_tolerance / math.sqrt(2.0)),
            (ca.sum1(t1 * axis_z), band * math.sin(ik.tilt_tolerance) / math.sqrt(2.0)),
            (ca.sum1(t2 * axis_z), band * math.sin(ik.tilt_tolerance) / math.sqrt(2.0)),
        ]
        if uni:
            rows.append((ca.sum1(t2 * axis_x), band * math.sin(ik.yaw_tolerance)))
        g = ca.vertcat(*[ca.vec(expr) for expr, _ in rows])
        bound = np.concatenate([np.full(k, b) for _, b in rows])
        dd = x[:, 2:] - 2.0 * x[:, 1:-1] + x[:, :-2]
        f = ca.sumsqr(dd) + params.regularization * ca.sumsqr(x - ca.DM(x0.T))
        options = {
            "ipopt.print_level": 0,
            "print_time": False,
            "ipopt.sb": "yes",
            "ipopt.max_iter": int(params.max_iter),
            "ipopt.tol": float(params.tolerance),
        }
        self.solver = ca.nlpsol("smooth", "ipopt", {"x": ca.vec(x), "f": f, "g": g}, options)
        lo = np.repeat(lower[:, None], k, axis=1)
        hi = np.repeat(upper[:, None], k, axis=1)
        lo[:, [0, -1]] = hi[:, [0, -1]] = x0[[0, -1]].T  # the run's ends stay put
        self.args = dict(
            x0=x0.T.reshape(-1, order="F"),
            lbx=lo.reshape(-1, order="F"),
            ubx=hi.reshape(-1, order="F"),
            lbg=-bound,
            ubg=bound,
        )
        self.shape = (k, n)

    def solve(self) -> tuple[np.ndarray, str]:
        """(angles (K, n) [rad], IPOPT's return status)."""
        sol = self.solver(**self.args)
        status = str(self.solver.stats().get("return_status", "unknown"))
        k, n = self.shape
        return np.asarray(sol["x"]).reshape(n, k, order="F").T, status


def smooth_ik(
    ik: IKResult,
    path: SurfacePath,
    robot: RobotModel,
    offset: np.ndarray,
    ik_params: IKParams,
    tool_class: str,
    params: SmoothingParams | None = None,
) -> SmoothingResult:
    """Smooth every contact run of an IK result (see the module docstring).

    Args:
        ik: the tracked IK result of ``path``.
        path: the surface path it tracks (waypoints indexed by ``ik.path.waypoint_index``).
        robot: the robot model.
        offset: the tool's contact-frame pose in the gripper frame, shape (7,).
        ik_params: the IK's tolerances, band and margin (the NLP keeps the same ones).
        tool_class: "unidirectional" (yaw constrained) or "omnidirectional".
        params: the NLP's settings.

    Returns:
        The IK result with each accepted run's angles replaced, and the per-run report.
    """
    from .tracking import UNIDIRECTIONAL, _Problem  # tracking imports this module's users

    params = SmoothingParams() if params is None else params
    chain = build_chain(robot, offset)
    prob = _Problem(robot, np.asarray(offset, dtype=float), ik_params, tool_class)
    lower = np.where(robot.continuous, -np.inf, prob.limits.lower)
    upper = np.where(robot.continuous, np.inf, prob.limits.upper)
    jp = ik.path
    angles = jp.angles.copy()
    rotations = quaternions_to_rotations(path.orientation)
    report: list[dict[str, Any]] = []
    for seg in jp.segments():
        if seg.kind != "stroke":
            continue
        rows = np.arange(len(angles))[seg.slice]
        if len(rows) < params.min_waypoints:
            continue
        wi = jp.waypoint_index[rows]
        x0 = angles[rows]
        nlp = _RunNLP(
            chain,
            path.position[wi],
            rotations[wi],
            x0,
            lower,
            upper,
            tool_class == UNIDIRECTIONAL,
            ik_params,
            params,
        )
        x, status = nlp.solve()
        ok = status in ("Solve_Succeeded", "Solved_To_Acceptable_Level") and _within(
            prob, x, path, wi, rotations
        )
        entry = {
            "first": int(rows[0]),
            "last": int(rows[-1]),
            "status": status,
            "accepted": bool(ok),
            "second_difference_before": second_difference(x0),
            "second_difference_after": second_difference(x) if ok else second_difference(x0),
        }
        report.append(entry)
        if ok:
            angles[rows] = x
    smoothed = replace(jp, angles=angles)
    errors = _errors(prob, angles, path, jp.waypoint_index, rotations, jp.contact)
    return SmoothingResult(replace(ik, path=smoothed, errors=errors), report)


def _state(prob, theta: np.ndarray, position: np.ndarray, rotation: np.ndarray, contact: bool):
    q = prob.robot.to_config(theta)
    return prob.solver.state(theta, q, None, 0.0, position, rotation, contact)


def _within(prob, x: np.ndarray, path: SurfacePath, wi: np.ndarray, rotations) -> bool:
    """Every row of ``x`` within the joint limits (margin) and the contact tolerances."""
    tol = prob.tol[1]
    for theta, k in zip(x, wi, strict=True):
        if not np.all(np.isfinite(theta)) or np.any(prob.limits.violation(theta) > 1e-9):
            return False
        step = _state(prob, theta, path.position[k], rotations[k], True)
        if np.any(prob.solver.errors(step) > tol):
            return False
    return True


def _errors(prob, angles, path, waypoint_index, rotations, contact) -> TaskErrors:
    """Exact task errors of every row, as the tracking reports them."""
    errs = np.array(
        [
            prob.solver.errors(_state(prob, a, path.position[k], rotations[k], bool(c)))
            for a, k, c in zip(angles, waypoint_index, contact, strict=True)
        ]
    )
    yaw = errs[:, 3] if errs.shape[1] > 3 else np.full(len(angles), math.nan)
    return TaskErrors(errs[:, 0], errs[:, 2], errs[:, 1], yaw, np.asarray(contact).copy())
