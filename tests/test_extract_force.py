"""Contact from force when the demonstration records it (extraction.force_contact)."""

from __future__ import annotations

import numpy as np
import pytest

from extraction import Demonstration, DemonstrationRejected, load_demonstration
from extraction.demonstration import save_demonstration_csv
from extraction.extract import ExtractionParams, extract_pattern
from extraction.force_contact import force_contact, force_signal, hysteresis
from extraction.simulator import SimParams, simulate

P = ExtractionParams()


def test_hysteresis_does_not_chatter():
    x = np.array([0.0, 2.5, 1.5, 0.9, 1.5, 2.0, 0.5])
    assert hysteresis(x, 2.0, 1.0).tolist() == [False, True, True, False, False, True, False]


def test_signals_recognized():
    n = np.array([0.0, 0.0, 1.0])
    f = {"fx": np.ones(3), "fy": np.ones(3), "fz": np.array([-5.0, 0.0, 3.0])}
    sig, name = force_signal(f, n)
    assert name == "fx,fy,fz" and sig.tolist() == [-5.0, 0.0, 3.0]
    sig, name = force_signal({"Pressure": np.array([1.0, -2.0])}, n)
    assert name == "pressure" and sig.tolist() == [1.0, -2.0]
    assert force_signal({"temperature": np.zeros(2)}, n) is None


def test_force_tells_a_hover_from_contact():
    """4 mm 'lifts' are contact for the height band; the force sensor knows better."""
    flat = SimParams(transfer_arc=0.0, tremor_amplitude=0.0005)
    sd = simulate("sweeper", seed=3, lift_height=0.004, params=flat, force=True)
    pat = extract_pattern(sd.demonstration, sd.surface).pattern
    assert pat.diagnostics["contact_signal"] == "force"
    assert pat.diagnostics["force_contact"]["signal"] == "fx,fy,fz"
    assert pat.repetitions == sd.truth["repetitions"]
    assert not pat.diagnostics["alternating"]
    # by height alone the diagonal hovers back are contact: no parallel structure
    with pytest.raises(DemonstrationRejected):
        extract_pattern(sd.demonstration, sd.surface, ExtractionParams(use_force=False))


def test_force_contact_ends_match_the_truth(tmp_path):
    sd = simulate("sponge", seed=4, force=True, rate=200.0)
    path = tmp_path / "demo.csv"
    save_demonstration_csv(sd.demonstration, path)
    demo = load_demonstration(path)
    assert {"fx", "fy", "fz"} <= set(demo.extras)
    height = sd.surface.to_surface(demo.position)[:, 2]
    fc = force_contact(demo.t, demo.extras, np.asarray(sd.surface.normal), height, P)
    truth = np.flatnonzero(np.diff(np.r_[0, sd.contact.astype(int), 0]))
    got = np.flatnonzero(np.diff(np.r_[0, fc.contact.astype(int), 0]))
    assert len(got) == len(truth)
    assert np.max(np.abs(got - truth)) <= 2  # within two samples at every stroke end
    pat = extract_pattern(demo, sd.surface).pattern
    assert pat.repetitions == sd.truth["repetitions"]


def test_curved_part_with_force():
    sd = simulate("sponge", seed=3, force=True, bend=0.08)
    pat = extract_pattern(sd.demonstration, sd.surface).pattern
    assert pat.diagnostics["surface_shape"]["used"]
    assert pat.repetitions == sd.truth["repetitions"]


def test_force_params_are_checked():
    with pytest.raises(Exception, match="force_contact_off"):
        ExtractionParams(force_contact_on=1.0, force_contact_off=2.0)
    demo = simulate("sponge", seed=4, force=True).demonstration
    plain = Demonstration(demo.t, demo.position, demo.orientation)
    height = demo.position[:, 2]
    assert force_contact(plain.t, plain.extras, np.array([0.0, 0.0, 1.0]), height, P) is None


def test_force_in_continuous_contact():
    """The tool presses almost all the time: the baseline is the lowest level, in the air."""
    sd = simulate("scrubber", seed=5, turns="contact", force=True)
    pat = extract_pattern(sd.demonstration, sd.surface).pattern
    assert pat.diagnostics["contact_signal"] == "force"
    assert pat.repetitions == sd.truth["repetitions"]


def write_force_bag(path, kind, demo, wrenches):
    """A bag of ``demo``'s poses on /tool_pose (frame base_link) and WrenchStamped topics
    ``wrenches``: {topic: (forces (N, 3) [N], frame_id, stamps [ns] or None: the poses')}."""
    from rosbags.rosbag1 import Writer as Writer1
    from rosbags.rosbag2 import Writer as Writer2
    from rosbags.typesys import Stores, get_typestore

    from test_bags import T0_NS, pose_message

    ros1 = kind == "ros1"
    store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    writer = Writer1(path) if ros1 else Writer2(path, version=9)
    serialize = store.serialize_ros1 if ros1 else store.serialize_cdr
    pose_t, wrench_t = "geometry_msgs/msg/PoseStamped", "geometry_msgs/msg/WrenchStamped"
    types = store.types
    vec = types["geometry_msgs/msg/Vector3"]
    with writer:
        poses = writer.add_connection("/tool_pose", pose_t, typestore=store)
        topics = {name: writer.add_connection(name, wrench_t, typestore=store) for name in wrenches}
        for i, t in enumerate(demo.t):
            ns = T0_NS + round(t * 1e9)
            msg = pose_message(store, ns, demo.position[i], demo.orientation[i])
            writer.write(poses, ns, serialize(msg, pose_t))
            for name, (forces, frame, stamps) in wrenches.items():
                if i >= len(forces):
                    continue
                stamp_ns = ns if stamps is None else int(stamps[i])
                stamp = types["builtin_interfaces/msg/Time"](
                    sec=stamp_ns // 1_000_000_000, nanosec=stamp_ns % 1_000_000_000
                )
                header = types["std_msgs/msg/Header"](
                    stamp=stamp, frame_id=frame, **({"seq": 0} if ros1 else {})
                )
                wrench = types["geometry_msgs/msg/Wrench"](
                    force=vec(*forces[i]), torque=vec(0.0, 0.0, 0.0)
                )
                out = types[wrench_t](header=header, wrench=wrench)
                writer.write(topics[name], ns + 1000, serialize(out, wrench_t))


def _world_forces(demo):
    return np.column_stack([demo.extras[c] for c in ("fx", "fy", "fz")])


@pytest.mark.parametrize("kind", ["ros1", "ros2"])
@pytest.mark.parametrize("same_frame", [True, False])
def test_bag_wrench_topic_decides_contact(tmp_path, kind, same_frame):
    sd = simulate("sweeper", seed=3, force=True, rate=50.0)
    demo = sd.demonstration
    path = tmp_path / ("demo.bag" if kind == "ros1" else "demo_bag")
    frame = "base_link" if same_frame else "ft_sensor"
    write_force_bag(path, kind, demo, {"/ft": (_world_forces(demo), frame, None)})
    loaded = load_demonstration(path)
    expected = {"fx", "fy", "fz"} if same_frame else {"force"}
    assert set(loaded.extras) == expected
    pat = extract_pattern(loaded, sd.surface).pattern
    assert pat.diagnostics["contact_signal"] == "force"
    assert pat.repetitions == sd.truth["repetitions"]


@pytest.mark.parametrize("kind", ["ros1", "ros2"])
def test_sensor_frame_wrench_with_the_tools_weight(tmp_path, kind):
    """A sensor in its own frame reads the tool's weight in the air (6 N, along its z) and
    the pressing against it (6 N - 12 N): the magnitude is about 6 N both in the air and
    in contact, so contact is read from the force along the sensor axis on which it
    varies most, not from its magnitude (before: no stroke found, exit 3)."""
    sd = simulate("sweeper", seed=3, force=True, rate=50.0)
    demo = sd.demonstration
    rng = np.random.default_rng(0)
    pressing = np.abs(_world_forces(demo) @ np.asarray(sd.surface.normal))
    pressing *= 12.0 / np.percentile(pressing, 99)  # 12 N pressing
    n = len(demo.t)
    forces = np.column_stack([rng.normal(0.0, 0.2, n), rng.normal(0.0, 0.2, n), -6.0 + pressing])
    magnitude = np.linalg.norm(forces, axis=1)
    air, pressed = magnitude[pressing < 1.0], magnitude[pressing > 11.0]
    assert abs(np.median(air) - np.median(pressed)) < 1.0  # the magnitude hides the pressing
    path = tmp_path / ("demo.bag" if kind == "ros1" else "demo_bag")
    write_force_bag(path, kind, demo, {"/ft": (forces, "ft_sensor", None)})
    pat = extract_pattern(load_demonstration(path), sd.surface).pattern
    assert pat.diagnostics["contact_signal"] == "force"
    assert pat.diagnostics["force_contact"]["baseline"] < -3.0  # the weight, in the air
    assert pat.repetitions == sd.truth["repetitions"]


def _bag_error(tmp_path, wrenches, params=None):
    from extraction import InvalidInput, LoadParams

    sd = simulate("sweeper", seed=3, force=True, rate=50.0)
    path = tmp_path / "demo_bag"
    write_force_bag(path, "ros2", sd.demonstration, wrenches(sd.demonstration))
    if params is None:
        with pytest.raises(InvalidInput) as info:
            load_demonstration(path)
        return str(info.value)
    return load_demonstration(path, params=LoadParams(**params))


def test_wrench_stamps_left_at_zero(tmp_path):
    msg = _bag_error(
        tmp_path, lambda d: {"/ft": (_world_forces(d), "base_link", np.zeros(len(d.t)))}
    )
    assert "row 1, field 'header.stamp'" in msg and "'/ft'" in msg
    assert "--set load.bag_stamp=log" in msg


@pytest.mark.parametrize("part", ["half", "other clock"])
def test_wrench_not_covering_the_poses(tmp_path, part):
    """A wrench over half the recording, or on another clock: its interpolation would hold
    its end values over the rest (before: strokes merged, exit 0, nothing said)."""
    from test_bags import T0_NS

    def wrenches(d):
        f = _world_forces(d)
        if part == "half":
            return {"/ft": (f[: len(f) // 2], "base_link", None)}
        return {"/ft": (f, "base_link", np.round(d.t * 1e9).astype(np.int64) + 1)}

    msg = _bag_error(tmp_path, wrenches)
    assert "'/ft': its stamps cover" in msg and "max_wrench_gap" in msg
    assert "--set load.wrench_topic=none" in msg
    assert T0_NS > 1e9  # the other clock starts at 1 ns, the poses at T0_NS


def test_wrench_gap_at_its_edge(tmp_path):
    """The wrench may start up to max_wrench_gap after the first pose: 0.08 s (4 samples
    at 50 Hz) late is accepted at the default 0.1 s and refused at 0.05 s."""
    from extraction import InvalidInput
    from test_bags import T0_NS

    def late(d):
        stamps = T0_NS + np.round(d.t * 1e9).astype(np.int64)
        return {"/ft": (_world_forces(d)[4:], "base_link", stamps[4:])}

    assert set(_bag_error(tmp_path, late, {}).extras) == {"fx", "fy", "fz"}
    with pytest.raises(
        InvalidInput, match=r"cover 0\.080 to .* \(more than max_wrench_gap, 0\.05 s"
    ):
        load_demonstration(tmp_path / "demo_bag", params=_params(max_wrench_gap=0.05))


def test_two_wrench_topics_need_a_choice(tmp_path):
    def two(d):
        f = _world_forces(d)
        return {"/ft_raw": (f + 3.0, "base_link", None), "/ft_comp": (f, "base_link", None)}

    msg = _bag_error(tmp_path, two)
    assert "2 geometry_msgs/msg/WrenchStamped topics (/ft_comp, /ft_raw)" in msg
    assert "field 'load.wrench_topic'" in msg
    chosen = load_demonstration(tmp_path / "demo_bag", params=_params(wrench_topic="/ft_comp"))
    assert set(chosen.extras) == {"fx", "fy", "fz"}
    assert not load_demonstration(tmp_path / "demo_bag", params=_params(wrench_topic="none")).extras
    from extraction import InvalidInput

    with pytest.raises(InvalidInput, match="no geometry_msgs/msg/WrenchStamped topic '/ft'"):
        load_demonstration(tmp_path / "demo_bag", params=_params(wrench_topic="/ft"))


def test_a_ros1_bag_is_told_in_ros1_type_names(tmp_path):
    """rosbags names every type the ROS 2 way; a ROS 1 user's messages say
    geometry_msgs/WrenchStamped."""
    from extraction import InvalidInput

    sd = simulate("sweeper", seed=3, force=True, rate=50.0)
    f = _world_forces(sd.demonstration)
    path = tmp_path / "demo.bag"
    wrenches = {"/ft_raw": (f + 3.0, "base_link", None), "/ft_comp": (f, "base_link", None)}
    write_force_bag(path, "ros1", sd.demonstration, wrenches)
    with pytest.raises(InvalidInput, match=r"2 geometry_msgs/WrenchStamped topics \(/ft_comp"):
        load_demonstration(path)


def test_nan_in_a_wrench(tmp_path):
    def nan(d):
        f = _world_forces(d)
        f[300, 2] = np.nan
        return {"/ft": (f, "base_link", None)}

    msg = _bag_error(tmp_path, nan)
    assert "row 301, field 'wrench.force.z'" in msg and "'/ft'" in msg and "not finite" in msg


def _params(**kw):
    from extraction import LoadParams

    return LoadParams(**kw)


@pytest.mark.parametrize("offset", [-8.0, 8.0, -30.0])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_force_offset_and_sign_in_the_air(offset, sign):
    """A sensor reading an offset in the air (the tool's weight: 8 N, larger than the
    pressing force, or 30 N), of either sign and with either sign convention of the
    pressing force: contact is where the force moves away from its level in the air,
    which is where the tool is highest (before, the lowest level of |F . n| was taken
    for the air's, and an offset opposite to the pressing and larger than it turned
    contact and air round: the returns in the air were learned as the strokes)."""
    sd = simulate("sweeper", seed=2, force=True)
    demo = sd.demonstration
    n = np.asarray(sd.surface.normal)
    f = np.column_stack([demo.extras[c] for c in ("fx", "fy", "fz")])
    f = sign * f + offset * n
    extras = {c: f[:, i] for i, c in enumerate(("fx", "fy", "fz"))}
    biased = Demonstration(demo.t, demo.position, demo.orientation, extras=extras)
    pat = extract_pattern(biased, sd.surface).pattern
    fc = pat.diagnostics["force_contact"]
    assert pat.diagnostics["contact_signal"] == "force"
    assert fc["baseline"] == pytest.approx(offset, abs=1.0)
    assert pat.repetitions == sd.truth["repetitions"]
    assert pat.application_sign == sd.truth["application_sign"]


def test_force_that_never_presses_says_so():
    """A force column of sensor noise only (an unplugged sensor, or kN): the rejection names
    the force and its levels and the use_force=false way out (before: 'never touches ...
    lowest point -0.002 m above it', inside the height band it quoted)."""
    sd = simulate("sweeper", seed=2, force=True)
    demo = sd.demonstration
    noise = np.random.default_rng(0).normal(0.0, 0.1, len(demo.t))
    quiet = Demonstration(demo.t, demo.position, demo.orientation, extras={"force": noise})
    with pytest.raises(DemonstrationRejected) as info:
        extract_pattern(quiet, sd.surface)
    assert info.value.reason == "no_contact"
    assert "the force never moves 2.0 N from its level in the air (column 'force'" in str(
        info.value
    )
    assert "--set use_force=false" in info.value.advice
    assert extract_pattern(quiet, sd.surface, ExtractionParams(use_force=False)).pattern
