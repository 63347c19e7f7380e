"""The point IK's fast loop takes the same steps as the loop it replaced: the previous
loop, kept here verbatim as the reference, and :meth:`PointSolver.solve` return the same
iterate, bit for bit, from many starts and goals of the PR2, the Panda and the UR5 (free
and fixed yaw, with and without the limits)."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from planner.ik.kinematics import JACOBIAN_FRAME
from planner.reach import PointParams, PointSolver
from planner.reach.solver import _solve
from planner.robot import load_robot
from planner.tools import get_tool

#: Random (start, goal) problems per robot and mode.
PROBLEMS = 40


def reference_solve(sv, theta0, goal, normal, basis, x_axis, iterations, clip=True):
    """The point IK loop before the fast one (verbatim but for ``self`` -> ``sv``):
    (theta, converged, position error, tilt, iterations)."""
    p = sv.params
    theta = np.clip(theta0, sv.lo, sv.hi) if clip else np.array(theta0, dtype=float)
    t1, t2 = basis[0], basis[1]
    goal_rot = None
    if x_axis is not None:
        goal_rot = np.column_stack([x_axis, np.cross(normal, x_axis), normal])
    scale = p.angular_scale
    n_rows = 5 if goal_rot is None else 6
    eye = np.eye(n_rows)
    damp = p.damping * eye
    e = np.empty(n_rows)
    rows = np.empty((n_rows, theta.size))
    pos_err = tilt = math.inf
    cos_tol = math.cos(p.tilt_tolerance)
    model, data, fid, neutral = sv.model, sv.data, sv.fid, sv.neutral
    lo, hi, mid = sv.lo, sv.hi, sv.mid
    posture = (p.posture_gain * 0.25) * sv.posture_w
    rhs = np.empty((n_rows, 2))
    best, since_best = math.inf, 0
    tol_pos, tol_yaw2 = p.position_tolerance, p.yaw_tolerance**2
    step_limit, stall = p.step_limit, p.stall_step
    integrate, jacobian, frame = pin.integrate, pin.computeFrameJacobian, JACOBIAN_FRAME
    sqrt, absolute = math.sqrt, np.abs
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
            ok_angle = cos_tilt >= cos_tol
            # (z x n) in the plane basis: (z x n).t1 = z.t2, (z x n).t2 = -z.t1.
            e[3] = scale * float(z @ t2)
            e[4] = -scale * float(z @ t1)
            rows[3:] = scale * (basis @ jac[3:])
        else:
            w = pin.log3(goal_rot @ rot.T)
            ok_angle = cos_tilt >= cos_tol and float(w @ w) <= tol_yaw2
            e[3:] = scale * w
            rows[3:] = scale * jac[3:]
        if pos_err <= tol_pos and ok_angle:
            tilt = math.acos(max(-1.0, min(1.0, cos_tilt)))
            return (theta, True, pos_err, tilt, it)
        size = float(e @ e)
        if size < p.progress * best:
            best, since_best = size, 0
        else:
            since_best += 1
        if it == iterations or since_best > p.patience:
            break
        rows[:3] = jac[:3]
        grad = (mid - theta) * posture
        rhs[:, 0] = e
        rhs[:, 1] = rows @ grad
        lm = p.error_damping * size
        sol = _solve(rows @ rows.T + damp + lm * eye, rhs)
        # Task step plus the posture gradient projected on the null space (I - J+ J).
        dq = rows.T @ (sol[:, 0] - sol[:, 1]) + grad
        big = float(absolute(dq).max())
        if big > step_limit:
            dq *= step_limit / big
        new = theta + dq
        if clip:
            np.minimum(np.maximum(new, lo, out=new), hi, out=new)
        if float(absolute(new - theta).max()) < stall:
            break
        theta = new
    tilt = math.acos(max(-1.0, min(1.0, cos_tilt)))
    return (theta, False, pos_err, tilt, it)


@pytest.mark.parametrize("name", ["pr2", "panda", "ur5"])
@pytest.mark.parametrize("fixed_yaw", [False, True])
@pytest.mark.parametrize("clip", [True, False])
def test_same_iterates_as_reference(name, fixed_yaw, clip):
    robot = load_robot(name)
    solver = PointSolver(robot, get_tool("sponge").offset, PointParams())
    rng = np.random.default_rng(3)
    lo = np.where(solver.limited, solver.lo, -math.pi)
    hi = np.where(solver.limited, solver.hi, math.pi)
    converged = 0
    for k in range(PROBLEMS):
        # a pose some configuration reaches, from a start near it (half) or anywhere
        target = lo + (hi - lo) * rng.random(lo.size)
        pin.framesForwardKinematics(solver.model, solver.data, solver.config(target))
        pose = solver.data.oMf[solver.fid]
        goal, rot = pose.translation + rng.normal(size=3) * 0.01, pose.rotation.copy()
        normal, basis = rot[:, 2].copy(), rot[:, :2].T.copy()
        near = target + rng.normal(size=lo.size) * 0.3
        theta0 = near if k % 2 else lo + (hi - lo) * rng.random(lo.size)
        axis = basis[0] if fixed_yaw else None
        want = reference_solve(solver, theta0, goal, normal, basis, axis, 40, clip)
        got = solver.solve(theta0, goal, normal, basis, axis, 40, clip)
        assert np.array_equal(got.theta, want[0])
        assert (got.converged, got.position_error, got.tilt, got.iterations) == want[1:]
        if got.converged:
            converged += 1
            jac = pin.computeFrameJacobian(
                solver.model, solver.data, solver.config(got.theta), solver.fid, JACOBIAN_FRAME
            )
            assert np.array_equal(got.jacobian, jac)
            assert solver.manipulability(got.theta, got.jacobian) == solver.manipulability(
                got.theta
            )
    # both outcomes are exercised
    assert 0 < converged < PROBLEMS
