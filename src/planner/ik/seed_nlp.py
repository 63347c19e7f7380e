"""The seed as a nonlinear program (CasADi + IPOPT): best joint-limit margin and
manipulability subject to reaching the first waypoint, then ranked branches.

Variables ``x = (theta (7,) [rad], t)``; parameters: the goal position ``g`` (3,) [m]
and rotation ``G`` (3, 3) (columns ``t1, t2, n``; ``n`` the surface normal). With the
contact frame's ``p(theta)``, axes ``x_c, z_c`` and Jacobian ``J(theta)`` (6, 7) from
:mod:`.symbolic`, the NLP is

    min   -(t + w * log sqrt(det(J J' + floor I))) + r * mean_i(((theta_i - c_i) / h_i)^2)
    s.t.  |n . (p - g)| <= b * tol_contact,  |t_k . (p - g)| <= b * tol_path / sqrt(2)
          |t_k . z_c| <= b * sin(tol_tilt) / sqrt(2),  n . z_c >= 0          (tilt)
          |t2 . x_c| <= b * sin(tol_yaw),  t1 . x_c >= 0   (uni-directional tools only)
          t <= (theta_i - lo_i) / h_i,  t <= (hi_i - theta_i) / h_i,  0 <= t <= 1
          lo_i + margin <= theta_i <= hi_i - margin

over the limited joints i (centre ``c_i``, half range ``h_i``); the regularisation also
pulls each continuous joint towards its start angle (``((theta_j - theta0_j) / pi)^2``). ``t`` is the epigraph of
the normalised joint-limit margin that :mod:`.seed` scores (the smallest distance to the
nearer limit over half the range), so maximising ``t`` maximises that margin smoothly;
``log`` manipulability is the first-order form of the seed's ``w * m / max(m)`` near
the best branch. The tolerances ``tol_*`` are the tracking's own (contact or lift); a
solution is accepted only if the tracking's exact error check passes on Pinocchio's pose.
Yaw is free for omni-directional tools (no working-direction task in the solver).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np
import pinocchio as pin

from ..errors import InvalidConfig
from .constraints.base import Step
from .constraints.joint_limits import JointLimits
from .seed import Seed, _wrap, rank_branches, starts
from .step import StepSolver
from .symbolic import chain_expressions


@dataclass(frozen=True)
class NLPSeedParams:
    """Settings of the seed NLP.

    Attributes:
        band_fraction: share of each task tolerance the NLP's constraints may use; the
            rest is slack for IPOPT's constraint tolerance. 0.5, as the tracking's QP bands.
        regularization: weight of the mean squared normalised distance to mid-range. Small
            (1e-3): it only picks one optimum along flat directions of the objective.
        det_floor: added to the diagonal of J J' inside the log det so singular starts
            stay finite. 1e-9: far below the eigenvalues of a reachable pose (> 1e-3).
        max_iter: IPOPT iterations per start. 150: a reachable start converges in < 60.
        tol: IPOPT's optimality tolerance. 1e-7: far below the tolerances of the tasks.
        hessian: IPOPT ``hessian_approximation``: "exact" (CasADi's symbolic Hessian) or
            "limited-memory" (L-BFGS).
    """

    band_fraction: float = 0.5
    regularization: float = 1e-3
    det_floor: float = 1e-9
    max_iter: int = 150
    tol: float = 1e-7
    hessian: str = "exact"

    def __post_init__(self) -> None:
        if not 0.0 < self.band_fraction <= 1.0:
            raise InvalidConfig("must be in (0, 1]", field="band_fraction")
        for name in ("regularization", "det_floor"):
            if not getattr(self, name) >= 0.0:
                raise InvalidConfig("must be >= 0", field=name)
        if not self.tol > 0.0:
            raise InvalidConfig("must be > 0", field="tol")
        if int(self.max_iter) < 1:
            raise InvalidConfig("must be >= 1", field="max_iter")
        if self.hessian not in ("exact", "limited-memory"):
            raise InvalidConfig("must be 'exact' or 'limited-memory'", field="hessian")


class SeedNLP:
    """The IPOPT solver of the seed NLP for one (step solver, limits) pair.

    Args:
        solver: the tracking's step solver (its contact model, tasks and tolerances).
        limits: joint limits with margin (``lower``/``upper`` shape (7,) [rad]).
        lower, upper: the joints' position limits without margin, shape (7,) [rad].
        continuous: True for unlimited joints, shape (7,).
        manipulability_weight: ``w`` of the objective (IKParams.manipulability_weight).
        params: NLP settings.
    """

    def __init__(
        self,
        solver: StepSolver,
        limits: JointLimits,
        *,
        lower: np.ndarray,
        upper: np.ndarray,
        continuous: np.ndarray,
        manipulability_weight: float,
        params: NLPSeedParams | None = None,
    ) -> None:
        self.solver = solver
        self.params = p = NLPSeedParams() if params is None else params
        self.tasks = {t.name: t for t in solver.tasks}
        self.unidirectional = "working_direction" in self.tasks
        kin = solver.kin
        n = int(kin.model.nv)
        limited = ~np.asarray(continuous, dtype=bool)
        self.limited = limited
        theta = ca.SX.sym("theta", n)
        t = ca.SX.sym("t")
        # Parameters: g (3), G column-major (9), then the start angles (n).
        par = ca.SX.sym("par", 12 + n)
        g, rot_goal, ref = par[:3], ca.reshape(par[3:12], 3, 3), par[12:]
        pos, rot, jac = chain_expressions(kin.model, kin.frame_id, pin.SE3.Identity(), theta)
        d = pos - g
        z, x = rot[:, 2], rot[:, 0]
        rows = [
            ca.dot(rot_goal[:, 2], d),
            ca.dot(rot_goal[:, 0], d),
            ca.dot(rot_goal[:, 1], d),
            ca.dot(rot_goal[:, 0], z),
            ca.dot(rot_goal[:, 1], z),
            ca.dot(rot_goal[:, 2], z),
        ]
        if self.unidirectional:
            rows += [ca.dot(rot_goal[:, 1], x), ca.dot(rot_goal[:, 0], x)]
        lo, hi = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
        lo_f, hi_f = np.where(limited, lo, -1.0), np.where(limited, hi, 1.0)
        self.center = 0.5 * (lo_f + hi_f)
        self.half = 0.5 * (hi_f - lo_f)
        self.lower, self.upper = lo, hi
        idx = np.flatnonzero(limited)
        for i in idx:
            rows.append((theta[i] - lo[i]) / self.half[i] - t)
            rows.append((hi[i] - theta[i]) / self.half[i] - t)
        self.n_task_rows = 8 if self.unidirectional else 6
        self.n_rows = len(rows)
        u = (theta[idx] - self.center[idx]) / self.half[idx]
        # log sqrt(det(J J' + floor I)) from the LDL' factors: a few hundred operations
        # where the cofactor expansion of a 6x6 det has thousands (and so its Hessian).
        diag, _, _ = ca.ldl(jac @ jac.T + p.det_floor * ca.SX.eye(jac.shape[0]))
        log_manip = 0.5 * ca.sum1(ca.log(diag))
        objective = -(t + manipulability_weight * log_manip)
        # Continuous joints: pulled towards their start angle by the same regularisation
        # (one half turn = one half range); the yaw of an omni-directional tool is free,
        # so without it the wrist roll would drift without bound.
        free = np.flatnonzero(~limited)
        v = (theta[free] - ref[free]) / math.pi
        objective += p.regularization * (ca.sumsqr(u) + ca.sumsqr(v)) / n
        nlp = {"x": ca.vertcat(theta, t), "p": par, "f": objective, "g": ca.vertcat(*rows)}
        opts = {
            "print_time": False,
            "ipopt.print_level": 0,
            "ipopt.sb": "yes",
            "ipopt.max_iter": int(p.max_iter),
            "ipopt.tol": p.tol,
            "ipopt.hessian_approximation": p.hessian,
            # Measured on the six sample patterns: more random starts converge (43 vs 39
            # of 72) and a solve is a little faster than with the monotone default.
            "ipopt.mu_strategy": "adaptive",
        }
        self.nlp = ca.nlpsol("seed_nlp", "ipopt", nlp, opts)
        self.lbx = np.append(np.where(limited, limits.lower, -np.inf), 0.0)
        self.ubx = np.append(np.where(limited, limits.upper, np.inf), 1.0)

    def bounds(self, contact: bool) -> tuple[np.ndarray, np.ndarray]:
        """(lbg, ubg) of the constraint rows for a contact or a lift goal."""
        b = self.params.band_fraction
        c = self.tasks["surface_contact"].tolerance(contact)
        pt = self.tasks["path_tracking"].tolerance(contact) / math.sqrt(2.0)
        tilt = math.sin(self.tasks["tool_tilt"].tolerance(contact)) / math.sqrt(2.0)
        hi = [b * c, b * pt, b * pt, b * tilt, b * tilt, np.inf]
        lo = [-b * c, -b * pt, -b * pt, -b * tilt, -b * tilt, 0.0]
        if self.unidirectional:
            yaw = math.sin(self.tasks["working_direction"].tolerance(contact))
            hi += [b * yaw, np.inf]
            lo += [-b * yaw, 0.0]
        m = self.n_rows - self.n_task_rows
        return np.array(lo + [0.0] * m), np.array(hi + [np.inf] * m)

    def solve(
        self,
        theta0: np.ndarray,
        goal_position: np.ndarray,
        goal_rotation: np.ndarray,
        contact: bool,
    ) -> tuple[np.ndarray, Step, bool]:
        """One IPOPT solve from ``theta0`` (7,) [rad].

        Returns:
            (theta (7,) [rad], the step state there, True when every task tolerance holds
            on Pinocchio's pose and theta is inside the limits with margin).
        """
        th0 = np.clip(np.asarray(theta0, dtype=float), self.lbx[:-1], self.ubx[:-1])
        lim = self.limited
        m0 = np.min(
            np.minimum(th0[lim] - self.lower[lim], self.upper[lim] - th0[lim]) / self.half[lim]
        )
        x0 = np.append(th0, float(np.clip(m0, 0.0, 1.0)))
        par = np.concatenate([goal_position, np.asarray(goal_rotation).reshape(-1, order="F"), th0])
        lbg, ubg = self.bounds(contact)
        sol = self.nlp(x0=x0, p=par, lbx=self.lbx, ubx=self.ubx, lbg=lbg, ubg=ubg)
        theta = np.asarray(sol["x"]).reshape(-1)[:-1]
        if not np.all(np.isfinite(theta)):
            theta = th0
        theta = np.clip(theta, self.lbx[:-1], self.ubx[:-1])
        s = self.solver
        step = s.state(
            theta, s.kin.robot.to_config(theta), None, 0.0, goal_position, goal_rotation, contact
        )
        ok = bool(np.all(s.errors(step) <= s.tolerances(contact)))
        return theta, step, ok


def nlp_seed_candidates(
    solver: StepSolver,
    limits: JointLimits,
    goal_position: np.ndarray,
    goal_rotation: np.ndarray,
    contact: bool,
    *,
    rest: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    continuous: np.ndarray,
    count: int,
    rng_seed: int,
    branch_distance: float,
    manipulability_weight: float,
    params: NLPSeedParams | None = None,
) -> tuple[list[Seed], list[tuple[np.ndarray, Step]]]:
    """All branches the NLP reaches from the starts, best first, and the failed starts.

    Same contract as :func:`.seed.seed_candidates`: starts are :func:`.seed.starts`
    (rest, mid-range, then ``count`` seeded random ones), branches are ranked by
    :func:`.seed.rank_branches`; deterministic for the same inputs and ``rng_seed``.
    """
    nlp = SeedNLP(
        solver,
        limits,
        lower=lower,
        upper=upper,
        continuous=continuous,
        manipulability_weight=manipulability_weight,
        params=params,
    )
    found: list[tuple[np.ndarray, np.ndarray]] = []
    failed: list[tuple[np.ndarray, Step]] = []
    for theta0 in starts(lower, upper, continuous, rest, count, rng_seed):
        theta, step, ok = nlp.solve(theta0, goal_position, goal_rotation, contact)
        if ok:
            found.append((_wrap(theta, continuous), step.jacobian))
        else:
            failed.append((theta, step))
    seeds = rank_branches(
        found,
        lower=lower,
        upper=upper,
        continuous=continuous,
        branch_distance=branch_distance,
        manipulability_weight=manipulability_weight,
    )
    return seeds, failed
