"""Seed branches of one waypoint, and the head of a path reversed for a backward pass.

:func:`branches` runs :mod:`.seed`'s multi-start (or :mod:`.seed_nlp`'s) at any
waypoint of a path, not only the first, and puts the branches clear of every collision
pair first (when every branch collides, :mod:`.seed_clear` searches clear ones): the
tracking seeds the first contact waypoint when no branch of the (raised) first waypoint
tracks the path, and reaches the waypoints before it backwards (:func:`reversed_head`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..path import SurfacePath
from ..robot import RobotModel
from .seed import Seed, seed_candidates
from .seed_clear import clear_seeds
from .seed_nlp import nlp_seed_candidates
from .targets import Targets

if TYPE_CHECKING:
    from .tracking import _Problem as Problem


def reversed_head(path: SurfacePath, k: int) -> SurfacePath:
    """Waypoints k, k-1, ..., 0 of ``path``."""
    return SurfacePath(
        position=path.position[k::-1],
        orientation=path.orientation[k::-1],
        contact=path.contact[k::-1],
        stroke=path.stroke[k::-1],
        surface=path.surface,
        tool_class=path.tool_class,
    )


def branches(prob: Problem, targets: Targets, k: int, robot: RobotModel) -> list[Seed]:
    """The seed branches of waypoint k, best first (those clear of every pair first; when
    none is, the clear ones :func:`.seed_clear.clear_seeds` finds, then the colliding
    ones); raises UnreachableWaypoint for k when no start reaches it."""
    params = prob.params
    ck = bool(targets.contact[k])
    common = dict(
        rest=robot.rest,
        lower=robot.lower,
        upper=robot.upper,
        continuous=robot.continuous,
        rng_seed=params.seed_rng_seed,
        branch_distance=params.branch_distance,
        manipulability_weight=params.manipulability_weight,
    )
    goal = (prob.solver, prob.limits, targets.position[k], targets.rotation[k], ck)
    if params.seed_method == "nlp":
        seeds, failed = nlp_seed_candidates(*goal, count=params.nlp_seed_starts, **common)
    else:
        newton = dict(
            count=params.seed_starts,
            iterations=params.seed_iterations,
            step_size=params.step_limit,
            **common,
        )
        seeds, failed = seed_candidates(*goal, **newton)
        if not seeds and params.posture_weight > 0.0:
            # The posture pull to mid-range can hold a projected Newton step off a goal
            # that is reachable only at the margin of a limit (near a singularity): its
            # fixed point leaves a residual. Search again without it.
            free = prob.without_posture()
            seeds, _ = seed_candidates(free, *goal[1:], **newton)
    if not seeds:
        tol = prob.tol[int(ck)]
        best = min(failed, key=lambda f: float(np.max(prob.solver.errors(f[1]) / tol)))
        raise prob.unreachable(k, targets, best[1], prob.solver.errors(best[1]))
    if prob.collision is not None:
        # Branches whose first pose keeps every pair at its margin go first.
        scene = prob.collision.scene
        clear = [scene.clearance(robot.to_config(sd.theta))[0] >= 0.0 for sd in seeds]
        if not any(clear) and params.seed_clearance:
            # Every branch collides: search again with the collision rows (:mod:`.seed_clear`);
            # its clear branches go first, the colliding ones stay as the fallback.
            goal_position, goal_rotation = targets.position[k], targets.rotation[k]
            return clear_seeds(prob, goal_position, goal_rotation, ck, seeds) + seeds
        seeds = [sd for _, sd in sorted(zip(clear, seeds, strict=True), key=lambda c: not c[0])]
    return seeds
