"""The task stack gives each task constraint's own errors and rows, to rounding."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from planner.ik import IKParams
from planner.ik.task_stack import TaskStack
from planner.ik.tracking import _Problem
from planner.robot import load_robot

SPONGE = np.array([0.0, 0.0, 0.12, 1.0, 0.0, 0.0, 0.0])


@pytest.mark.parametrize("tool_class", ["unidirectional", "omnidirectional"])
def test_stack_matches_the_constraints_one_by_one(tool_class):
    robot = load_robot("pr2")
    prob = _Problem(robot, SPONGE, IKParams(), tool_class)
    solver = prob.solver
    assert solver.stack is not None
    rng = np.random.default_rng(3)
    for i in range(12):
        theta = robot.rest + rng.normal(0.0, 0.3, robot.nv)
        q = robot.to_config(theta)
        p, _, _ = solver.kin.evaluate(q)
        goal_p = p + rng.normal(0.0, 0.01, 3)
        goal_r = Rotation.from_rotvec(rng.normal(0.0, 1.0, 3)).as_matrix()
        step = solver.state(theta, q, None, 0.02, goal_p, goal_r, bool(i % 2))
        errors, rows, bounds = solver.stack.evaluate(step)
        ref = [t.rows(step) for t in solver.tasks]
        np.testing.assert_allclose(errors, [t.error(step) for t in solver.tasks], atol=1e-12)
        np.testing.assert_allclose(rows, np.vstack([r.matrix for r in ref]), atol=1e-9)
        for b, field in zip(bounds, ("target", "lower", "upper"), strict=True):
            want = np.concatenate([getattr(r, field) for r in ref])
            np.testing.assert_allclose(b, want, atol=1e-9)


def test_other_task_lists_have_no_stack():
    robot = load_robot("pr2")
    tasks = _Problem(robot, SPONGE, IKParams(), "omnidirectional").solver.tasks
    assert TaskStack.supports(tasks)
    assert not TaskStack.supports(tasks[:2])
    assert not TaskStack.supports(tasks[::-1])
    with pytest.raises(ValueError):
        TaskStack(tasks[:2])
