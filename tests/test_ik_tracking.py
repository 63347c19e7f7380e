"""IK on surface paths: tolerances at every waypoint, limits, failures, determinism."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from planner.errors import CollisionUnavoidable, InvalidConfig, UnreachableWaypoint
from planner.ik import IKParams, solve_ik
from planner.path import SurfacePath
from planner.robot import load_robot

SPONGE = np.array([0.0, 0.0, 0.12, 1.0, 0.0, 0.0, 0.0])
SQUEEGEE = np.array([0.0, 0.0, 0.22, 1.0, 0.0, 0.0, 0.0])
#: A reachable training-size surface corner at torso 0.15 m, and a small one inside it.
ORIGIN = (0.42, -0.45, 0.65)


def raster(
    origin,
    size,
    *,
    yaw=0.0,
    spacing=0.005,
    stroke_gap=0.05,
    lift=0.03,
    lift_n=6,
    alternate=True,
    tool_class="omnidirectional",
    edge=0.01,
) -> SurfacePath:
    """Straight strokes along the surface x, stepped along y, with arched lifts between."""
    length, width = size
    c, s = math.cos(yaw), math.sin(yaw)
    rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    o = np.asarray(origin, dtype=float)
    xs = np.arange(edge, length - edge + 1e-9, spacing)
    pos, quat, contact, stroke = [], [], [], []
    for k, y in enumerate(np.arange(edge, width - edge + 1e-9, stroke_gap)):
        forward = not alternate or k % 2 == 0
        rk = rz if forward else rz @ np.diag([-1.0, -1.0, 1.0])
        qk = Rotation.from_matrix(rk).as_quat()
        first = o + rz @ np.array([xs[0] if forward else xs[-1], y, 0.0])
        if k > 0:
            a = pos[-1]
            for t in np.linspace(0.0, 1.0, lift_n + 2)[1:-1]:
                pos.append(a + (first - a) * t + [0.0, 0.0, lift * math.sin(math.pi * t)])
                quat.append(quat[-1] if t < 0.5 else qk)
                contact.append(False)
                stroke.append(-1)
        for x in xs if forward else xs[::-1]:
            pos.append(o + rz @ np.array([x, y, 0.0]))
            quat.append(qk)
            contact.append(True)
            stroke.append(k)
    return SurfacePath(
        np.array(pos), np.array(quat), np.array(contact), np.array(stroke), tool_class=tool_class
    )


def line(a, b, n=120, tool_class="omnidirectional") -> SurfacePath:
    """One straight contact stroke from a to b (world, z up)."""
    d = np.subtract(b, a)
    yaw = math.atan2(d[1], d[0])
    quat = np.tile([0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)], (n, 1))
    return SurfacePath(
        np.linspace(a, b, n), quat, np.ones(n, bool), np.zeros(n, int), tool_class=tool_class
    )


@pytest.fixture(scope="module")
def robot():
    return load_robot()


@pytest.fixture(scope="module")
def omni(robot):
    path = raster(ORIGIN, (0.20, 0.16))
    return path, solve_ik(path, robot, SPONGE)


@pytest.fixture(scope="module")
def uni(robot):
    path = raster(ORIGIN, (0.20, 0.16), alternate=False, tool_class="unidirectional")
    return path, solve_ik(path, robot, SQUEEGEE)


def _independent_errors(robot, path, angles, offset):
    """Contact distance [m], tilt [rad], in-plane error [m], yaw [rad] by robot.fk."""
    goals = Rotation.from_quat(path.orientation).as_matrix()
    out = np.empty((len(path), 4))
    for k, theta in enumerate(angles):
        p, r = robot.fk(theta, offset)
        g = goals[k]
        d = p - path.position[k]
        out[k] = (
            abs(g[:, 2] @ d),
            math.acos(min(1.0, g[:, 2] @ r[:, 2])),
            np.linalg.norm(g[:, :2].T @ d),
            abs(math.atan2(g[:, 1] @ r[:, 0], g[:, 0] @ r[:, 0])),
        )
    return out


@pytest.mark.parametrize("case", ["omni", "uni"])
def test_tolerances_and_limits_hold_at_every_waypoint(robot, case, request):
    path, res = request.getfixturevalue(case)
    offset = SPONGE if case == "omni" else SQUEEGEE
    params = IKParams()
    jp = res.path
    assert len(jp) == len(path)
    np.testing.assert_array_equal(jp.waypoint_index, np.arange(len(path)))
    np.testing.assert_array_equal(jp.contact, path.contact)
    np.testing.assert_array_equal(jp.stroke, path.stroke)
    err = _independent_errors(robot, path, jp.angles, offset)
    c = path.contact
    assert err[c, 0].max() <= params.contact_tolerance
    assert err[c, 1].max() <= params.tilt_tolerance
    assert err[c, 2].max() <= params.path_tolerance
    assert err[~c, 0].max() <= params.lift_tolerance
    assert err[~c, 2].max() <= params.lift_tolerance
    assert err[~c, 1].max() <= params.lift_tilt_tolerance
    if case == "uni":
        assert err[c, 3].max() <= params.yaw_tolerance
    # The reported errors are the achieved ones.
    np.testing.assert_allclose(res.errors.contact_distance, err[:, 0], atol=1e-9)
    np.testing.assert_allclose(res.errors.tilt, err[:, 1], atol=1e-6)
    np.testing.assert_allclose(res.errors.in_plane, err[:, 2], atol=1e-9)
    # Joint limits with margin, and the per-step velocity bound.
    m = robot.position_margin
    lim = ~robot.continuous
    assert np.all(jp.angles[:, lim] >= robot.lower[lim] + m - 1e-9)
    assert np.all(jp.angles[:, lim] <= robot.upper[lim] - m + 1e-9)
    dist = np.linalg.norm(np.diff(path.position, axis=0), axis=1)
    dt = np.maximum(dist / params.reference_speed, params.min_step_duration)
    step = np.abs(np.diff(jp.angles, axis=0))
    assert np.all(step <= robot.velocity * dt[:, None] + 1e-9)
    assert step.max() < 1.0  # no branch flip, no 2 pi jump


def test_uni_directional_tool_follows_the_working_direction(robot, uni, omni):
    path, res = uni
    assert np.all(res.errors.yaw[path.contact] <= IKParams().yaw_tolerance)
    assert np.all(np.isnan(omni[1].errors.yaw))  # omni: yaw free, not reported


def test_one_qp_iteration_per_warm_waypoint(omni):
    path, res = omni
    inner = ~np.r_[True, (path.stroke[1:] != path.stroke[:-1])]
    assert np.median(res.iterations[inner]) == 1
    assert res.iterations.max() <= IKParams().stroke_start_iterations


def test_deterministic(robot, omni):
    path, res = omni
    again = solve_ik(path, robot, SPONGE)
    assert again.path.angles.tobytes() == res.path.angles.tobytes()
    assert again.errors.tilt.tobytes() == res.errors.tilt.tobytes()


def test_base_pose_invariance(robot, omni):
    """Moving the base and the path together gives the same joint path."""
    path, res = omni
    pose = np.array([0.3, -0.1, 0.4])
    moved_robot = load_robot(base_pose=pose)
    c, s = math.cos(pose[2]), math.sin(pose[2])
    rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    rot = Rotation.from_matrix(rz) * Rotation.from_quat(path.orientation)
    moved = SurfacePath(
        path.position @ rz.T + [pose[0], pose[1], 0.0],
        rot.as_quat(),
        path.contact,
        path.stroke,
        tool_class=path.tool_class,
    )
    out = solve_ik(moved, moved_robot, SPONGE)
    np.testing.assert_allclose(out.path.angles, res.path.angles, atol=1e-6)


def test_far_surface_is_unreachable_at_the_first_waypoint(robot):
    path = line([3.0, -0.2, 0.65], [3.2, -0.2, 0.65], n=20)
    with pytest.raises(UnreachableWaypoint) as exc:
        solve_ik(path, robot, SPONGE, IKParams(seed_starts=4))
    assert exc.value.index == 0 and exc.value.stroke == 0
    assert exc.value.joint is None
    assert exc.value.position == pytest.approx((3.0, -0.2, 0.65))
    assert exc.value.residual > 0.0
    assert exc.value.exit_code == 4


def test_joint_limit_is_named(robot):
    """Sweeping to the left of the right arm needs the shoulder pan past its limit."""
    path = line([0.45, -0.3, 0.65], [0.45, 0.8, 0.65], n=220)
    with pytest.raises(UnreachableWaypoint) as exc:
        solve_ik(path, robot, SPONGE, IKParams(max_branches=1, avoid_collisions=False))
    assert exc.value.joint == "r_shoulder_pan_joint"
    assert 0 < exc.value.index < len(path) - 1
    assert exc.value.position[1] > 0.2
    assert "r_shoulder_pan_joint" in str(exc.value)


def test_reaching_across_the_body_is_a_named_collision(robot):
    """With collision avoidance the same sweep stops earlier: the upper arm would enter
    the margin around the torso before the shoulder pan reaches its limit."""
    path = line([0.45, -0.3, 0.65], [0.45, 0.8, 0.65], n=220)
    with pytest.raises(CollisionUnavoidable) as exc:
        solve_ik(path, robot, SPONGE, IKParams(max_branches=1))
    assert set(exc.value.links) == {"torso_lift_link", "r_upper_arm_link"}
    assert exc.value.exit_code == 4 and 0 < exc.value.index < len(path) - 1


def test_invalid_inputs(robot, omni):
    path, _ = omni
    with pytest.raises(InvalidConfig, match="tool class"):
        solve_ik(path, robot, SPONGE, tool_class="sideways")
    with pytest.raises(InvalidConfig, match="offset"):
        solve_ik(path, robot, SPONGE[:6])
    bad = SurfacePath(
        np.full((2, 3), np.nan), np.tile([0, 0, 0, 1.0], (2, 1)), [True, True], [0, 0]
    )
    with pytest.raises(InvalidConfig, match="NaN"):
        solve_ik(bad, robot, SPONGE)


def test_sparse_transfers_are_tracked_through_intermediate_goals(robot):
    """A transfer given as one 15 cm jump (no lift samples) is still reached, on-branch."""
    path = raster(ORIGIN, (0.15, 0.16), lift_n=0, stroke_gap=0.07)
    res = solve_ik(path, robot, SPONGE)
    assert len(res.path) == len(path)
    jumps = np.flatnonzero(np.linalg.norm(np.diff(path.position, axis=0), axis=1) > 0.05) + 1
    assert jumps.size >= 1
    assert np.all(res.iterations[jumps] > 1)  # several intermediate goals were tracked
    err = _independent_errors(robot, path, res.path.angles, SPONGE)
    assert err[path.contact, 0].max() <= IKParams().contact_tolerance


@pytest.mark.parametrize(
    ("tool", "offset", "target"),
    [
        ("squeegee", SQUEEGEE, ((0.25, 0.20), (0.42, -0.40, 0.65))),
        # Regression: the tiling's transfers are single jumps between lift points; without
        # intermediate goals the duster's transfer at waypoint 166 was reported unreachable.
        (
            "duster",
            np.array([0.0, 0.0, 0.25, 1.0, 0.0, 0.0, 0.0]),
            ((0.30, 0.40), (0.38, -0.50, 0.65)),
        ),
    ],
)
def test_tiled_demonstration_pattern_end_to_end(robot, tool, offset, target):
    """The tiling's output (one lift point per stroke end) for a learned pattern."""
    tiling = pytest.importorskip("planner.tiling")
    from importlib.resources import files

    from extraction import Surface, load_demonstration, load_surface
    from extraction.extract import extract_pattern

    samples = files("extraction.samples")
    demo = load_demonstration(str(samples / f"{tool}.csv"))
    pattern = extract_pattern(demo, load_surface(str(samples / "training.yaml"))).pattern
    path = tiling.synthesize(pattern, Surface(*target), tool_width=0.1, tool_depth=0.02)
    res = solve_ik(path, robot, offset, tool_class=pattern.tool_class)
    err = _independent_errors(robot, path, res.path.angles, offset)
    c = path.contact
    assert err[c, 0].max() <= IKParams().contact_tolerance
    assert err[c, 1].max() <= IKParams().tilt_tolerance
    assert err[c, 2].max() <= IKParams().path_tolerance
    assert [s.kind for s in res.path.segments()].count("stroke") == path.n_strokes


def test_yaw_is_free_for_omni_and_followed_for_uni(robot):
    """Turning the path's x axis by pi changes nothing for an omni tool, the wrist for a uni."""
    a, b = [0.45, -0.35, 0.65], [0.60, -0.35, 0.65]
    base = line(a, b, n=40)
    flip = Rotation.from_quat(base.orientation) * Rotation.from_euler("z", math.pi)
    for tool_class in ("omnidirectional", "unidirectional"):
        p0 = SurfacePath(base.position, base.orientation, base.contact, base.stroke)
        p1 = SurfacePath(base.position, flip.as_quat(), base.contact, base.stroke)
        r0 = solve_ik(p0, robot, SPONGE, tool_class=tool_class)
        r1 = solve_ik(p1, robot, SPONGE, tool_class=tool_class)
        diff = np.abs(r0.path.angles - r1.path.angles).max()
        if tool_class == "omnidirectional":
            assert diff < 1e-6
        else:
            assert diff > 1.0  # the contact x axis turned round
            assert np.all(r1.errors.yaw <= IKParams().yaw_tolerance)


def test_every_bounded_ik_parameter_is_accepted_at_its_edges_and_refused_past_them():
    """The task tolerances included: at 1e-9 the step matrix was singular (exit 1)."""
    from planner.ik.params import IK_RANGES

    for name, (lo, hi) in IK_RANGES.items():
        cast = type(getattr(IKParams(), name))
        for ok in (lo, hi):
            assert getattr(IKParams(**{name: cast(ok)}), name) == cast(ok)
        below = lo - 1 if cast is int else lo * (1 - 1e-9)
        above = hi + 1 if cast is int else hi * (1 + 1e-9)
        for bad in (below, above):
            if cast is int and bad < 0:
                continue  # a negative count is refused by its own rule
            with pytest.raises(InvalidConfig, match=name):
                IKParams(**{name: bad})
