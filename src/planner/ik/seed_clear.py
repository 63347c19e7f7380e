"""The collision-aware seed: branches of a waypoint that keep every pair at its margin.

:mod:`.seed`'s multi-start is collision-blind (projected Newton steps of the tasks
only), so every branch it finds may hold a pair of the collision scene inside its margin:
the PR2 reaching back past its right side keeps its upper arm in the torso's hull there
(where the reach map, which judges the same scene, finds a clear solution near the upper
arm roll's limit). :func:`branches` puts the clear branches first; when there is none,
:func:`clear_seeds` searches again with the scene's collision rows in every step:

- from each colliding branch, best first (the nearest clear solution is usually a
  small motion away), then, when none of those ends clear,
- from :func:`.seed.starts` (rest, mid-range, ``seed_starts`` seeded random ones),

each in order until ``max_branches`` distinct clear branches (as many as the tracking
tries) are found.

A step of this search (:func:`solve_clear_pose`) is the tracking's step QP without its
task bands (``StepSolver.solve(..., soft=True)``): the Newton step's cost (the tasks'
least squares, damping, posture) under the joint limits with margin, the trust region
``step_limit`` (``collision_step_limit`` while a pair is inside its margin, as the
tracking's) and the velocity-damper rows of
:class:`~.constraints.CollisionAvoidance`, which pull a pair inside its margin out and
let no pair close in on it by more than ``collision_gain`` of its slack. A solution counts
when every task tolerance holds and every measured pair keeps at least its required
distance (slack >= 0, stricter than the tracking's ``collision_tolerance``). Solutions are
grouped and ranked as :mod:`.seed`'s (:func:`.seed.rank_branches`).

Deterministic: the same inputs give the same seeds in the same order. The search runs
only when every branch of :mod:`.seed` collides, so a waypoint with a clear branch is
seeded exactly as without it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .constraints import CollisionAvoidance, JointLimits
from .constraints.base import Box, Step
from .seed import Seed, _wrap, aim_rotation, rank_branches, starts
from .step import StepSolver

if TYPE_CHECKING:
    from .tracking import _Problem as Problem

#: A step of the search shorter than this [rad] ends a start that has not converged. The
#: collision rows can hold a start at a fixed point off the goal (a pair at its margin
#: blocking the way there), which the steps approach geometrically: measured on PR2
#: points behind the shoulder, 30 of 60 iterations went on steps that moved the tool
#: less than 0.1 mm. A step of 1e-4 rad moves a point 1 m out by 0.1 mm, a tenth of the
#: path tolerance; a pair inside its margin is pushed out by at least half a collision
#: tolerance per step (the rows aim one tolerance above the margin), well over this.
CLEAR_STALL_STEP = 1e-4


def solve_clear_pose(
    solver: StepSolver,
    collision: CollisionAvoidance,
    limits: JointLimits,
    theta0: np.ndarray,
    goal_position: np.ndarray,
    goal_rotation: np.ndarray,
    contact: bool,
    iterations: int,
    trust: Box,
    near: Box,
) -> tuple[np.ndarray, Step, bool]:
    """Steps with collision rows from ``theta0`` (7,) [rad] to one goal.

    ``solver`` must hold ``collision`` among its inequalities. ``trust``: the step's trust
    region [rad]; ``near``: the smaller one while a pair is inside its margin. Stops when
    every tolerance holds with every measured pair at slack >= 0, after ``iterations``
    steps, or when a step is shorter than :data:`CLEAR_STALL_STEP`.

    Returns:
        (theta (7,) [rad], the final step state, True when it is such a solution).
    """
    theta = np.clip(theta0, limits.lower, limits.upper)
    to_config = solver.kin.robot.to_config
    tol = solver.tolerances(contact)
    free_yaw = all(t.name != "working_direction" for t in solver.tasks)
    boxes = (limits,)
    q = to_config(theta)
    step = solver.state(theta, q, None, 0.0, goal_position, goal_rotation, contact)
    for it in range(iterations + 1):
        collision.proximity(theta, q)
        slack, _ = collision.slack(step)
        clear = not slack.size or float(slack[0]) >= 0.0
        if clear and np.all(solver.errors(step) <= tol):
            return theta, step, True
        if it == iterations:
            break
        aim = step._replace(goal_rotation=aim_rotation(step.rotation, goal_rotation, free_yaw))
        region = near if slack.size and float(slack[0]) < 0.0 else trust
        dq = solver.solve(aim, boxes, extra=region, soft=True).x
        if not np.all(np.isfinite(dq)) or float(np.max(np.abs(dq))) < CLEAR_STALL_STEP:
            break
        theta = theta + dq
        q = to_config(theta)
        step = solver.state(theta, q, None, 0.0, goal_position, goal_rotation, contact)
    return theta, step, False


def clear_seeds(
    prob: Problem,
    goal_position: np.ndarray,
    goal_rotation: np.ndarray,
    contact: bool,
    colliding: list[Seed],
) -> list[Seed]:
    """Clear branches of one goal, best first (empty when none is found): first from the
    ``colliding`` branches' angles, then, if none of those ends clear, from the seed's
    starts, each until ``max_branches`` distinct ones are found (see the module doc).
    ``prob`` must have a collision scene."""
    params, robot, collision = prob.params, prob.robot, prob.collision
    assert collision is not None
    # A step solver of its own: the tracking's warm-starts its QP from its last solve, so
    # a search that finds nothing leaves the tracking exactly as it would be without it.
    solver = StepSolver(
        prob.kin, prob.solver.tasks, params, prob.center, prob.limited, prob.inequalities
    )
    goal = (goal_position, goal_rotation, contact, params.seed_iterations)
    regions = (prob.trust, prob.collision_trust)
    origins = [np.array([s.theta for s in colliding]).reshape(-1, robot.nv)]
    origins.append(
        starts(
            robot.lower,
            robot.upper,
            robot.continuous,
            robot.rest,
            params.seed_starts,
            params.seed_rng_seed,
        )
    )
    rank = dict(
        lower=robot.lower,
        upper=robot.upper,
        continuous=robot.continuous,
        branch_distance=params.branch_distance,
        manipulability_weight=params.manipulability_weight,
    )
    for thetas in origins:
        found: list[tuple[np.ndarray, np.ndarray]] = []
        seeds: list[Seed] = []
        for theta0 in thetas:
            theta, step, ok = solve_clear_pose(
                solver, collision, prob.limits, theta0, *goal, *regions
            )
            if ok:
                found.append((_wrap(theta, robot.continuous), step.jacobian))
                seeds = rank_branches(found, **rank)
                if len(seeds) >= params.max_branches:
                    break  # as many as the tracking tries
        if seeds:
            return seeds
    return []
