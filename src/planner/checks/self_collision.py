"""Clearance of the arm's collision meshes from the robot's body, on the full URDF model.

At every sample the check places every collision mesh of the moving arm (links named
with the arm's side prefix, ``r_`` for the PR2's right arm) and of the body
(:data:`BODY_LINKS`) by forward kinematics of the plan's replay (held joints from
``robot.fixed_joints``, every other joint at the URDF's neutral), and measures with coal
the signed distance of each arm hull to each body hull (convex hulls, as
:mod:`planner.checks.collision`: a hull contains its mesh, so the check errs on the safe
side).

The body is what the right arm can reach: the base, the torso, the head (pan, tilt, the
stereo camera box) and the tilting laser. The head and the laser are at the URDF neutral
unless the plan holds them (0: looking straight ahead, a level laser).

The left arm is NOT part of the body. A plan holds only the torso, so the left arm would
stand at its URDF neutral, which is not tucked: every joint at 0 stretches it straight
out in front of the robot at shoulder height (torso 0.15 m: palm at x = 0.77 m,
y = +0.19 m, z = 0.94 m in base_link, finger tips at x = 0.94 m), right where the right
arm works. Checking against a pose the robot is not in would report collisions that do
not happen and hide the ones that do; the PR2 tucks its left arm before cleaning.

Excluded pairs (:data:`EXCLUDED_PAIRS`) overlap by construction, measured on the hulls at
the planner's rest pose ([-0.7, -0.4, -1.2, -1.0, 0, -1.5, 0] rad, torso 0.15 m) and, to
show that no configuration separates them, over 200 uniform random arm configurations
within the URDF limits (the largest signed distance found):

- ``shoulder_pan_link`` / ``torso_lift_link``: -189.3 mm at rest (at most -187.8 mm);
- ``shoulder_pan_link`` / ``base_link``: -166.8 mm at rest (at most -164.0 mm): the
  shoulder's hull reaches down to z = 0.45 m, into the base's hull (top at 0.71 m); over
  the torso lift's travel, -254.5 mm (0 m) to -36.5 mm (0.31 m);
- ``shoulder_lift_link`` / ``torso_lift_link``: -61.2 mm at rest (at most -58.9 mm).

The two shoulder / torso pairs move with the torso and do not depend on its height.

Every other pair is checked. ``upper_arm_roll_link`` / ``torso_lift_link`` (excluded by
the planner's reach module) is +110.3 mm apart at rest and up to +182.6 mm elsewhere, so
it does not touch by construction, and it is checked; so is ``upper_arm_link`` /
``torso_lift_link`` (+27.1 mm at rest).

Cost: the broad phase bounds each (sample, arm mesh, body mesh) pair from below by a
separating-axis test against the body hull's bounding box in its own frame (it contains
the hull): the arm hull's box first, then its vertices for the pairs near the minimum;
coal measures the few pairs the bounds cannot rule out
(:func:`planner.checks.meshes.lazy_minimum`).
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import InvalidConfig
from .item import CheckItem, judge
from .meshes import (
    ArmMesh,
    arm_meshes,
    box_bounds,
    clearance_item,
    hull_bounds,
    lazy_minimum,
    link_meshes,
    mesh_poses,
    side_prefix,
    signed_distance,
)
from .plan_file import PlanData
from .replay import Replay, resolve_urdf

#: The body links the arm must not touch (those of the PR2 URDF that carry collision
#: meshes and that the right arm can reach; the left arm is left out, see above).
BODY_LINKS = (
    "base_link",
    "torso_lift_link",
    "head_pan_link",
    "head_tilt_link",
    "double_stereo_link",
    "laser_tilt_mount_link",
)
#: (arm link without its side prefix, body link) pairs whose hulls overlap in every
#: configuration (measured above): they are not checked.
EXCLUDED_PAIRS = (
    ("shoulder_pan_link", "torso_lift_link"),
    ("shoulder_pan_link", "base_link"),
    ("shoulder_lift_link", "torso_lift_link"),
)


def body_meshes(urdf_meshes: tuple[ArmMesh, ...]) -> tuple[ArmMesh, ...]:
    """The meshes of :data:`BODY_LINKS` among ``urdf_meshes``, in their order."""
    return tuple(mesh for mesh in urdf_meshes if mesh.link in BODY_LINKS)


def checked_pairs(arm: tuple[ArmMesh, ...], body: tuple[ArmMesh, ...], prefix: str) -> np.ndarray:
    """Which (arm mesh, body mesh) pairs are checked, shape (K, B) bool."""
    excluded = {(prefix + a, b) for a, b in EXCLUDED_PAIRS}
    return np.array([[(a.link, b.link) not in excluded for b in body] for a in arm])


def relative_poses(
    rotation: np.ndarray, translation: np.ndarray, k: int, body: int
) -> tuple[np.ndarray, np.ndarray]:
    """Poses of the first ``k`` meshes (the arm) in the frame of mesh ``body``.

    Args:
        rotation: root-from-mesh rotations, shape (N, M, 3, 3).
        translation: mesh origins in the root frame, shape (N, M, 3) [m].

    Returns:
        rotation, shape (N, k, 3, 3), and translation, shape (N, k, 3) [m]: body-from-arm.
    """
    inverse = np.swapaxes(rotation[:, body], 1, 2)  # (N, 3, 3): body-from-root
    r = np.einsum("nij,nkjl->nkil", inverse, rotation[:, :k])
    t = np.einsum("nij,nkj->nki", inverse, translation[:, :k] - translation[:, body, None])
    return r, t


def check_self_clearance(plan: PlanData, replay: Replay, penetration: float) -> CheckItem:
    """``self_clearance``: min signed distance of every arm mesh to the body, all samples.

    Args:
        plan: the plan.
        replay: its robot.
        penetration: largest penetration accepted [m]; the check passes when the minimum
            signed distance is ``>= -penetration``.

    Returns:
        The item: value the minimum signed distance [m] over samples and checked pairs
        (negative: penetrating), limit ``-penetration``, the worst sample, its pair and
        the count of offending samples.

    Raises:
        InvalidConfig: ``penetration`` is not a non-negative length; the joint names share
            no side prefix; the URDF's collision meshes cannot be loaded, none is on the
            arm, or none is on the body.
    """
    if not (math.isfinite(penetration) and penetration >= 0.0):
        raise InvalidConfig(
            f"must be a non-negative length [m], got {penetration!r}", field="self_penetration"
        )
    urdf = resolve_urdf(plan.urdf, plan.folder, plan.source)
    prefix = side_prefix(plan)
    arm = arm_meshes(urdf, prefix)
    body = body_meshes(link_meshes(urdf))
    checked = checked_pairs(arm, body, prefix)
    if not checked.any():
        raise InvalidConfig(
            f"the URDF has no collision geometry on the body links {', '.join(BODY_LINKS)}",
            source=str(urdf),
            field="robot.urdf",
        )
    rows = np.flatnonzero(np.all(np.isfinite(plan.positions), axis=1))
    skipped = plan.positions.shape[0] - rows.size
    note = f"; {skipped} non-finite samples not replayed" if skipped else ""
    limit = -penetration
    if rows.size == 0:
        return judge("self_clearance", np.nan, limit, unit="m", relation=">=", detail=note[2:])
    k = len(arm)
    rotation, translation = mesh_poses(
        replay, arm + body, plan.positions[rows], replay.world_from_root()
    )
    # per body mesh b: the arm in b's bounding-box frame (G_b shifted to the box centre)
    frames = []
    for b, mesh in enumerate(body):
        r, t = relative_poses(rotation, translation, k, k + b)
        frames.append((r, t - mesh.centre, mesh.extent))
    bound = np.stack([box_bounds(arm, r, t, half) for r, t, half in frames], axis=2)
    bound[:, ~checked] = np.inf

    def refine(near: np.ndarray) -> np.ndarray:
        return np.stack(
            [hull_bounds(arm, r, t, half, near[:, :, b]) for b, (r, t, half) in enumerate(frames)],
            axis=2,
        )

    def exact(s: int, j: int, b: int) -> float:
        r, t, _ = frames[b]
        return signed_distance(arm[j], r[s, j], t[s, j] + body[b].centre, body[b].hull)

    best, (s, j, b), offending = lazy_minimum(bound, refine, exact, limit)
    sample = int(rows[s])
    at = f"sample {sample} (t={plan.time[sample]:.4f} s), {arm[j].link} {{distance}} {body[b].link}"
    return clearance_item("self_clearance", best, penetration, sample, at, offending, note)
