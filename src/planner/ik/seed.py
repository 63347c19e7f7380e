"""The seed: a constrained multi-start IK of the first waypoint, best branch first.

Each start (the rest configuration, the mid-range configuration, then
``seed_starts`` deterministic random ones) runs projected damped Newton steps of the
tracking cost (box: joint limits with margin and a trust region of ``step_limit``).
Converged solutions are grouped into branches (``branch_distance``) and ranked by

    score = margin + manipulability_weight * manipulability / max(manipulability)

where ``margin`` is the smallest distance of a limited joint to its nearer limit as a
fraction of half its range (1 = centred, 0 = at the margin) and manipulability is
``sqrt(det(J J'))`` of the contact frame's 6x7 Jacobian.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .constraints.base import Box, Step
from .constraints.joint_limits import JointLimits
from .step import StepSolver

#: A seed step shorter than this [rad] means the start has stalled.
STALL_STEP = 1e-7

#: Largest rotation [rad] a seed step aims at. The tilt and yaw rows are sines of their
#: angles (:mod:`.constraints.tool_tilt`, :mod:`.constraints.working_direction`), which
#: vanish at 180 degrees too: from a start more than 90 degrees off, Newton would
#: converge to the tool facing away from the surface or working backwards (measured: 14
#: of the 26 starts of a UR5 duster seed). Beyond this angle a step aims at the
#: rotation this far along the geodesic towards the goal instead; 1 rad keeps the aim
#: well inside the sines' monotone range.
SEED_ROTATION_STEP = 1.0


@dataclass(frozen=True)
class Seed:
    """One branch's IK solution of the first waypoint.

    Attributes:
        theta: joint angles, shape (7,) [rad] (continuous joints in (-pi, pi]).
        score: branch score (higher is better).
        margin: normalised joint-limit margin in [0, 1].
        manipulability: sqrt(det(J J')) [m^3 rad^3 units mixed; comparison only].
    """

    theta: np.ndarray
    score: float
    margin: float
    manipulability: float


def _wrap(theta: np.ndarray, continuous: np.ndarray) -> np.ndarray:
    out = theta.copy()
    out[continuous] = np.mod(out[continuous] + math.pi, 2.0 * math.pi) - math.pi
    return out


def starts(
    lower: np.ndarray,
    upper: np.ndarray,
    continuous: np.ndarray,
    rest: np.ndarray,
    count: int,
    rng_seed: int,
) -> np.ndarray:
    """Start configurations, shape (2 + count, 7) [rad]: rest, mid-range, then random."""
    lo = np.where(continuous, -math.pi, lower)
    hi = np.where(continuous, math.pi, upper)
    rng = np.random.default_rng(rng_seed)
    rand = lo + (hi - lo) * rng.random((count, lower.size))
    mid = np.where(continuous, 0.0, 0.5 * (lo + hi))
    return np.vstack([np.clip(rest, lo, hi), mid, rand])


def solve_pose(
    solver: StepSolver,
    limits: JointLimits,
    theta0: np.ndarray,
    goal_position: np.ndarray,
    goal_rotation: np.ndarray,
    contact: bool,
    iterations: int,
    step_size: float,
    boxes: tuple = (),
    stall_step: float = STALL_STEP,
) -> tuple[np.ndarray, Step, bool]:
    """Projected damped Newton from ``theta0`` to one goal inside ``limits`` (+ ``boxes``).

    Stops when every tolerance holds, after ``iterations`` steps, or when a step is
    shorter than ``stall_step`` [rad] (stalled against a limit or at a local minimum).

    Returns:
        (theta (7,) [rad], the final step state, True when every task tolerance holds).
    """
    theta = np.clip(theta0, limits.lower, limits.upper)
    q = solver.kin.robot.to_config(theta)
    tol = solver.tolerances(contact)
    trust = np.full(theta.size, step_size)
    region = Box(-trust, trust)
    all_boxes = (limits, *boxes)
    step = solver.state(theta, q, None, 0.0, goal_position, goal_rotation, contact)
    free_yaw = all(t.name != "working_direction" for t in solver.tasks)
    stack, tol_list = solver.stack, tol.tolist()
    for _ in range(iterations):
        if (
            np.all(solver.errors(step) <= tol)
            if stack is None
            else all(e <= t for e, t in zip(stack.errors(step), tol_list, strict=True))
        ):
            return theta, step, True
        aim = step._replace(goal_rotation=aim_rotation(step.rotation, goal_rotation, free_yaw))
        dq = solver.newton(aim, all_boxes, extra=region)
        if not np.all(np.isfinite(dq)) or float(np.max(np.abs(dq))) < stall_step:
            break
        theta = theta + dq
        q = solver.kin.robot.to_config(theta)
        step = solver.state(theta, q, None, 0.0, goal_position, goal_rotation, contact)
    return theta, step, bool(np.all(solver.errors(step) <= tol))


def aim_rotation(rotation: np.ndarray, goal: np.ndarray, free_yaw: bool) -> np.ndarray:
    """The rotation (3, 3) a seed step aims at from ``rotation`` towards ``goal``.

    ``goal`` itself within :data:`SEED_ROTATION_STEP`; else the rotation that far along
    the geodesic from ``rotation`` to ``goal`` or, with ``free_yaw``, along the shortest
    turn of the z axis onto the goal's (the yaw about it is the task's to choose).
    """
    if free_yaw:
        z, n = rotation[:, 2], goal[:, 2]
        angle = math.acos(min(1.0, max(-1.0, float(z @ n))))
        if angle <= SEED_ROTATION_STEP:
            return goal
        axis = np.cross(z, n)
        norm = float(np.linalg.norm(axis))
        if norm < 1e-9:  # exactly opposite: any axis perpendicular to z
            axis = rotation[:, 0]
            norm = 1.0
        return pin.exp3(axis * (SEED_ROTATION_STEP / norm)) @ rotation
    w = pin.log3(rotation.T @ goal)
    angle = float(np.linalg.norm(w))
    if angle <= SEED_ROTATION_STEP:
        return goal
    return rotation @ pin.exp3(w * (SEED_ROTATION_STEP / angle))


def seed_candidates(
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
    iterations: int,
    step_size: float,
    rng_seed: int,
    branch_distance: float,
    manipulability_weight: float,
) -> tuple[list[Seed], list[tuple[np.ndarray, Step]]]:
    """All branches reaching the goal, best first, and every failed start's end state.

    Deterministic: same inputs and ``rng_seed`` give the same list in the same order.
    """
    found: list[tuple[np.ndarray, np.ndarray]] = []
    failed: list[tuple[np.ndarray, Step]] = []
    for theta0 in starts(lower, upper, continuous, rest, count, rng_seed):
        theta, step, ok = solve_pose(
            solver, limits, theta0, goal_position, goal_rotation, contact, iterations, step_size
        )
        if ok:
            found.append((_wrap(theta, continuous), step.jacobian))
        else:
            failed.append((theta, step))
    return rank_branches(
        found,
        lower=lower,
        upper=upper,
        continuous=continuous,
        branch_distance=branch_distance,
        manipulability_weight=manipulability_weight,
    ), failed


def rank_branches(
    found: list[tuple[np.ndarray, np.ndarray]],
    *,
    lower: np.ndarray,
    upper: np.ndarray,
    continuous: np.ndarray,
    branch_distance: float,
    manipulability_weight: float,
) -> list[Seed]:
    """Distinct branches of ``found`` (theta (7,) [rad], wrapped; J (6, 7)), best first.

    A solution within ``branch_distance`` [rad] of an earlier one is the same branch.
    """
    branches: list[tuple[np.ndarray, np.ndarray]] = []
    for theta, jac in found:
        diff = [np.abs(_wrap(theta - b, continuous)).max() for b, _ in branches]
        if not diff or min(diff) > branch_distance:
            branches.append((theta, jac))
    if not branches:
        return []
    limited = ~continuous
    half = 0.5 * (upper[limited] - lower[limited])
    margins, manips = [], []
    for theta, jac in branches:
        t = theta[limited]
        margins.append(float(np.min(np.minimum(t - lower[limited], upper[limited] - t) / half)))
        manips.append(math.sqrt(max(float(np.linalg.det(jac @ jac.T)), 0.0)))
    top = max(manips) or 1.0
    seeds = [
        Seed(theta, m + manipulability_weight * w / top, m, w)
        for (theta, _), m, w in zip(branches, margins, manips, strict=True)
    ]
    order = sorted(range(len(seeds)), key=lambda i: (-seeds[i].score, i))
    return [seeds[i] for i in order]
