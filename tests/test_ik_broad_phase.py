"""The collision scene's broad phase never changes what a query answers.

A query returns the pairs whose exact (coal) distance is below their threshold; the
motion bounds and the bounding spheres only decide which pairs need not be measured.
Checked here against a brute force that measures every pair at every configuration:
the same pairs and distances along real tracked paths (PR2, Panda, UR5), and the same
joint path when the tracking runs on the brute force.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from extraction import Surface
from planner.ik import IKParams, collision_scene, solve_ik
from planner.ik.collision_scene import CollisionScene, Proximity
from planner.ik.constraints import CollisionAvoidance
from planner.path import SurfacePath
from planner.robot import load_robot

SURFACES = {
    "pr2": Surface(size=(0.3, 0.4), origin=(0.38, -0.5, 0.65), yaw=0.0),
    "panda": Surface(size=(0.3, 0.4), origin=(0.3, -0.2, 0.0), yaw=0.0),
    "ur5": Surface(size=(0.3, 0.4), origin=(0.30, -0.10, 0.0), yaw=0.0),
}
#: The sponge's contact frame in the mounting point [x, y, z, qx, qy, qz, qw].
SPONGE = np.array([0.0, 0.0, 0.12, 1.0, 0.0, 0.0, 0.0])

#: A short contact line per robot on its surface (start [m], direction, tool z down).
LINES = {
    "pr2": (np.array([0.45, -0.40, 0.65]), np.array([0.0, -1.0, 0.0])),
    "panda": (np.array([0.40, -0.10, 0.0]), np.array([0.0, 1.0, 0.0])),
    "ur5": (np.array([0.35, -0.05, 0.0]), np.array([0.0, 1.0, 0.0])),
}


def _line(name: str, n: int = 30) -> SurfacePath:
    start, direction = LINES[name]
    pos = start + np.linspace(0.0, 0.08, n)[:, None] * direction
    return SurfacePath(
        pos,
        np.tile([0.0, 0.0, 0.0, 1.0], (n, 1)),
        np.ones(n, bool),
        np.zeros(n, int),
        surface=SURFACES[name],
        tool_class="omnidirectional",
    )


def _brute(scene: CollisionScene, q: np.ndarray, activation: float) -> Proximity:
    """Every pair measured by coal at q; those below ``required + activation``."""
    scene.place(q)
    rows = [scene.distance(k) for k in range(len(scene.pairs))]
    dist = np.array([r[0] for r in rows])
    near = np.flatnonzero(dist < scene.required + activation)
    near = near[np.argsort(dist[near], kind="stable")]
    pick = [rows[k] for k in near]
    return Proximity(
        near,
        dist[near],
        *(np.array([r[i] for r in pick]).reshape(-1, 3) for i in (1, 2, 3)),
    )


@pytest.fixture(scope="module")
def tracked():
    """(robot, scene, joint path) of the sponge's line per robot."""
    out = {}
    for name in LINES:
        robot = load_robot(name)
        path = _line(name)
        res = solve_ik(path, robot, SPONGE, IKParams())
        p = IKParams()
        scene = CollisionScene(
            robot, path.surface, p.collision_margin, self_margin=p.self_collision_margin
        )
        out[name] = (robot, scene, res.path.angles, path)
    return out


@pytest.mark.parametrize("small", [None, 0, 10_000], ids=["default", "arrays", "one-by-one"])
@pytest.mark.parametrize("name", list(LINES))
def test_query_along_a_tracked_path_equals_the_brute_force(tracked, name, small, monkeypatch):
    """Queries in path order (the motion bounds carried from one to the next) and at a
    few jumps back answer exactly what measuring every pair answers, whether the
    candidate pairs are bounded as arrays or one at a time (``SMALL_CHECK``)."""
    if small is not None:
        monkeypatch.setattr(collision_scene, "SMALL_CHECK", small)
    robot, _, angles, path = tracked[name]
    p = IKParams()
    scene = CollisionScene(
        robot, path.surface, p.collision_margin, self_margin=p.self_collision_margin
    )
    activation = IKParams().collision_activation
    order = list(range(angles.shape[0])) + [0, angles.shape[0] - 1, 3]
    seen = 0
    for k in order:
        q = robot.to_config(angles[k])
        for act in (activation, 0.0, 0.2):
            got = scene.query(q, act, angles[k])
            ref = _brute(scene, q, act)
            np.testing.assert_array_equal(got.pair, ref.pair)
            np.testing.assert_allclose(got.distance, ref.distance, rtol=0, atol=1e-9)
            np.testing.assert_allclose(got.normal, ref.normal, rtol=0, atol=1e-6)
            seen += got.pair.size
    assert seen > 0  # some pair came near: the comparison is not vacuous


@pytest.mark.parametrize("name", list(LINES))
def test_tracking_on_the_brute_force_gives_the_same_joint_path(tracked, name, monkeypatch):
    """The joint path does not depend on the broad phase (every pair measured every time
    gives the same angles to 1e-9 rad)."""
    robot, _, angles, path = tracked[name]
    monkeypatch.setattr(
        CollisionScene,
        "query",
        lambda self, q, activation, angles=None, candidates=None: _brute(self, q, activation),
    )
    brute = solve_ik(path, robot, SPONGE, IKParams())
    np.testing.assert_allclose(brute.path.angles, angles, rtol=0, atol=1e-9)


@pytest.mark.parametrize("name", list(LINES))
def test_tracking_measuring_every_step_gives_the_same_joint_path(tracked, name, monkeypatch):
    """The slack bounds that spare the tracking a measurement (CollisionAvoidance.floor)
    decide only what the measured slack decides: measuring at every step gives the same
    angles, bit for bit, and the same iterations."""
    robot, _, angles, path = tracked[name]
    lazy = solve_ik(path, robot, SPONGE, IKParams())

    def measured(self, theta, q):
        self.proximity(theta, q)
        return self.least(theta)[0]

    monkeypatch.setattr(CollisionAvoidance, "floor", measured)
    every = solve_ik(path, robot, SPONGE, IKParams())
    np.testing.assert_array_equal(every.path.angles, lazy.path.angles)
    np.testing.assert_array_equal(every.iterations, lazy.iterations)


@pytest.mark.parametrize("name", list(LINES))
def test_sphere_bounds_are_conservative_at_random_configurations(name):
    """Both ways of bounding (one pair at a time, and all at once) are at most the coal
    distance of every pair, and agree."""
    robot = load_robot(name)
    scene = CollisionScene(robot, SURFACES[name], 0.02)
    rng = np.random.default_rng(5)
    lo = np.where(np.isfinite(robot.lower), robot.lower, -math.pi)
    hi = np.where(np.isfinite(robot.upper), robot.upper, math.pi)
    every = np.arange(len(scene.pairs))
    for _ in range(8):
        scene.place(robot.to_config(rng.uniform(lo, hi)))
        exact = np.array([scene.distance(k)[0] for k in every])
        whole = scene.bounds()
        one = np.concatenate(
            [scene._sphere_bounds(every[i : i + 4]) for i in range(0, every.size, 4)]
        )
        assert np.all(whole <= exact + 1e-9)
        np.testing.assert_allclose(one, whole, rtol=0, atol=1e-12)
