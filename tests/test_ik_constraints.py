"""Each IK constraint's narrow answer, the step QP's own check, and IKParams validation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner.errors import InvalidConfig
from planner.ik import IKParams
from planner.ik.constraints import (
    JointLimits,
    PathTracking,
    Step,
    SurfaceContact,
    ToolTilt,
    VelocityLimits,
    WorkingDirection,
)
from planner.ik.qp import StepQP

INF = math.inf


def _step(**kw) -> Step:
    base = dict(
        theta=np.zeros(7),
        theta_prev=None,
        dt=0.1,
        position=np.zeros(3),
        rotation=np.eye(3),
        jacobian=np.vstack([np.eye(3, 7), np.eye(3, 7, 3)]),
        goal_position=np.zeros(3),
        goal_rotation=np.eye(3),
        contact=True,
    )
    base.update(kw)
    return Step(**base)


def test_joint_limits_box_keeps_margin():
    lo = np.array([-1.0, -2.0, -INF, 0.0, -1.0, -1.0, -INF])
    hi = np.array([1.0, 2.0, INF, 1.0, 1.0, 1.0, INF])
    lim = JointLimits(lo, hi, 0.1)
    theta = np.array([0.5, 0.0, 7.0, 0.5, 0.0, 0.0, -9.0])
    box = lim.box(_step(theta=theta))
    np.testing.assert_allclose(box.upper[[0, 1, 3]], [0.4, 1.9, 0.4])
    np.testing.assert_allclose(box.lower[[0, 1, 3]], [-1.4, -1.9, -0.4])
    assert np.isinf(box.lower[2]) and np.isinf(box.upper[6])  # continuous: free
    np.testing.assert_allclose(
        lim.violation(np.array([1.2, 0, 0, -0.5, 0, 0, 0])), [0.3, 0, 0, 0.6, 0, 0, 0]
    )


def test_velocity_limits_bound_the_change_since_the_previous_waypoint():
    vel = VelocityLimits(np.full(7, 2.0))
    assert np.all(np.isinf(vel.box(_step()).upper))  # first waypoint: unbounded
    prev = np.zeros(7)
    theta = np.full(7, 0.05)  # already moved 0.05 rad this step
    box = vel.box(_step(theta=theta, theta_prev=prev, dt=0.1))
    np.testing.assert_allclose(box.upper, 0.15)
    np.testing.assert_allclose(box.lower, -0.25)


def test_surface_contact_row():
    sc = SurfaceContact(5e-4, 5e-3, 0.5)
    s = _step(position=np.array([0.0, 0.0, 1e-3]))  # 1 mm above the plane
    rows = sc.rows(s)
    assert rows.matrix.shape == (1, 7)
    np.testing.assert_allclose(rows.target, [-2.0])  # two tolerances to go down
    np.testing.assert_allclose([rows.lower[0], rows.upper[0]], [-2.5, -1.5])
    assert sc.error(s) == pytest.approx(1e-3)
    assert sc.tolerance(False) == 5e-3
    np.testing.assert_allclose(sc.rows(s._replace(contact=False)).target, [-0.2])


def test_path_tracking_rows_ignore_the_normal():
    pt = PathTracking(1e-3, 5e-3, 0.5)
    s = _step(position=np.array([3e-3, -4e-3, 9.0]))
    assert pt.error(s) == pytest.approx(5e-3)
    np.testing.assert_allclose(pt.rows(s).target, [-3.0, 4.0])


def test_tilt_and_working_direction_errors():
    tilt = ToolTilt(math.radians(1.0), math.radians(5.0), 0.5)
    yaw = WorkingDirection(math.radians(2.0), math.radians(5.0), 0.5)
    a = math.radians(3.0)
    rx = np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])
    rz = np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])
    assert tilt.error(_step(rotation=rx)) == pytest.approx(a)
    assert tilt.error(_step(rotation=rz)) == pytest.approx(0.0, abs=1e-12)
    assert yaw.error(_step(rotation=rz)) == pytest.approx(a)
    assert tilt.rows(_step()).matrix.shape == (2, 7)
    assert yaw.rows(_step()).matrix.shape == (1, 7)


def test_step_qp_solves_and_checks_its_answer():
    qp = StepQP(7, 2, eps=1e-7, max_iter=4000, residual_tolerance=1e-4)
    h = np.eye(7)
    g = -np.ones(7)  # unconstrained optimum: dq = 1
    a = np.zeros((2, 7))
    a[0, 0] = 1.0
    a[1, 1] = 1.0
    lo = np.r_[np.full(7, -0.5), -INF, -INF]
    hi = np.r_[np.full(7, 0.5), 0.2, INF]
    res = qp.solve(h, g, a, lo, hi)
    assert res.ok
    np.testing.assert_allclose(res.x, [0.2, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5], atol=1e-4)
    # Infeasible: a task row outside the box; our own check says so.
    bad = qp.solve(h, g, a, lo, np.r_[np.full(7, 0.5), -0.8, INF])
    assert not bad.ok and bad.residual > 1e-4


@pytest.mark.parametrize("field", ["contact_tolerance", "tilt_tolerance", "reference_speed"])
def test_params_reject_non_positive(field):
    with pytest.raises(InvalidConfig) as exc:
        IKParams(**{field: 0.0})
    assert exc.value.field == field


def test_params_reject_bad_band_and_counts():
    with pytest.raises(InvalidConfig):
        IKParams(band_fraction=1.5)
    with pytest.raises(InvalidConfig):
        IKParams(max_iterations=0)
