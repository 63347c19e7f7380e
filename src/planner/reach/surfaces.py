"""Seeded random surfaces around the PR2's right-arm workspace (base at the origin).

The surfaces the reach map's agreement is measured on (:mod:`planner.reach.agreement`):
level and tilted, far and near, every floor footprint clear of the base.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy.spatial.transform import Rotation

from extraction import Surface
from extraction.plain import plain

from ..errors import InvalidConfig
from ..robot import RobotModel, load_robot
from .footprint import base_clear_of_table


@dataclass(frozen=True)
class SurfaceSampler:
    """Ranges of :func:`random_surfaces` about the arm's shoulder (base at the origin).

    The defaults are tuned to the PR2's right arm (the default robot).

    Attributes:
        side: range of each side L, W [m]. 0.2-0.8 m: a tray to a desk.
        height: range of the surface centre's height [m]. 0.5-1.0 m: coffee table to
            counter, about the shoulder (0.89 m at torso 0.15 m).
        distance: range of the surface centre's horizontal distance from the shoulder
            [m]. 0.35-0.85 m: from inside the 0.82 m wrist reach to its edge, so most
            maps are partly reachable.
        bearing: range of the direction of the centre from the shoulder about world z
            [rad]. -100..+20 deg: the right arm's side and front.
        near_fraction: fraction of surfaces drawn small and near instead [-], so some
            maps are fully reachable.
        near_side, near_distance, near_height: the near surfaces' ranges [m]. Sides
            0.2-0.35 m, centre 0.4-0.6 m from the shoulder, 0.6-0.85 m high: inside the
            reach of a tool held down.
        tilt_fraction: fraction of surfaces with a tilted normal [-].
        tilt: range of the tilt of a tilted normal from vertical [rad]. 10-35 deg:
            drafting tables, a car hood.
        base_clearance: the surface's floor footprint stays this far outside the base's
            [m]. 3 cm, as base placement keeps.
        max_draws: draws per surface before giving up on a clear footprint.
    """

    side: tuple[float, float] = (0.2, 0.8)
    height: tuple[float, float] = (0.5, 1.0)
    distance: tuple[float, float] = (0.35, 0.85)
    bearing: tuple[float, float] = (math.radians(-100.0), math.radians(20.0))
    near_fraction: float = 0.25
    near_side: tuple[float, float] = (0.2, 0.35)
    near_distance: tuple[float, float] = (0.4, 0.6)
    near_height: tuple[float, float] = (0.6, 0.85)
    tilt_fraction: float = 0.25
    tilt: tuple[float, float] = (math.radians(10.0), math.radians(35.0))
    base_clearance: float = 0.03
    max_draws: int = 1000

    def __post_init__(self) -> None:
        ranges = ("side", "height", "distance", "bearing", "tilt")
        for name in ranges + ("near_side", "near_distance", "near_height"):
            lo, hi = getattr(self, name)
            if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
                raise InvalidConfig(
                    f"must be a finite range lo <= hi, got {plain((lo, hi))}", field=name
                )
        if min(self.side[0], self.near_side[0]) <= 0.0:
            raise InvalidConfig("sides must be positive [m]", field="side")
        for name in ("tilt_fraction", "near_fraction"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise InvalidConfig("must be in [0, 1]", field=name)
        if self.max_draws < 1:
            raise InvalidConfig("must be >= 1", field="max_draws")


def random_surfaces(
    count: int,
    rng_seed: int = 0,
    sampler: SurfaceSampler = SurfaceSampler(),
    robot: RobotModel | None = None,
) -> tuple[Surface, ...]:
    """``count`` seeded random surfaces whose floor footprint clears the base at the origin.

    The shoulder is the first arm joint's origin and the footprint the robot's
    (``robot``: at base pose [0, 0, 0]; ``None``: the default robot).

    Each surface is near (with probability ``near_fraction``: the near ranges) or not;
    each draw: sides, centre (bearing and distance from the shoulder, height), yaw about
    world z, and with probability ``tilt_fraction`` a normal tilted about a random
    horizontal axis; draws whose footprint is within ``base_clearance`` of the base
    footprint are redrawn.

    Raises:
        InvalidConfig: no clear draw in ``max_draws`` (ranges that put every surface on
            the base).
    """
    if count < 0:
        raise InvalidConfig(f"must be >= 0, got {count}", field="count")
    rng = np.random.default_rng(rng_seed)
    s = sampler
    rob = load_robot(base_pose=[0.0, 0.0, 0.0]) if robot is None else robot
    data = rob.model.createData()
    pin.forwardKinematics(rob.model, data, rob.to_config(rob.rest))
    shoulder = data.oMi[1].translation[:2].copy()
    out: list[Surface] = []
    for _ in range(count):
        near = bool(rng.random() < s.near_fraction)
        side, distance, heights = (
            (s.near_side, s.near_distance, s.near_height)
            if near
            else (s.side, s.distance, s.height)
        )
        for _draw in range(s.max_draws):
            L, W = (float(v) for v in rng.uniform(*side, size=2))
            bearing = float(rng.uniform(*s.bearing))
            dist = float(rng.uniform(*distance))
            height = float(rng.uniform(*heights))
            yaw = float(rng.uniform(-math.pi, math.pi))
            normal = np.array([0.0, 0.0, 1.0])
            if rng.random() < s.tilt_fraction:
                axis_angle = float(rng.uniform(-math.pi, math.pi))
                tilt = float(rng.uniform(*s.tilt))
                axis = np.array([math.cos(axis_angle), math.sin(axis_angle), 0.0])
                normal = Rotation.from_rotvec(tilt * axis).apply(normal)
            centre = np.array(
                [
                    shoulder[0] + dist * math.cos(bearing),
                    shoulder[1] + dist * math.sin(bearing),
                    height,
                ]
            )
            probe = Surface((L, W), (0.0, 0.0, 0.0), yaw, tuple(normal))
            origin = centre - np.asarray(probe.rotation[:, :2]) @ np.array([0.5 * L, 0.5 * W])
            surf = Surface((L, W), tuple(float(v) for v in origin), yaw, tuple(normal))
            if base_clear_of_table(np.zeros(3), rob.footprint, surf, s.base_clearance):
                out.append(surf)
                break
        else:
            raise InvalidConfig(
                f"no surface clear of the base in {s.max_draws} draws", field="max_draws"
            )
    return tuple(out)
