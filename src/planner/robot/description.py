"""The robot YAML (``robots/pr2.yaml``): reading, validating, and building its model.

:func:`load_robot` reads the file (a bundled robot by name, ``pr2`` by default, or a
file path), checks every key, builds the reduced world-placed model
(:mod:`planner.robot.urdf`) and returns a :class:`~planner.robot.model.RobotModel`.
Limits come from the URDF; the YAML may only tighten them. Every
:class:`~planner.errors.InvalidConfig` names the file, the field and, for per-joint
values, the joint. The keys are documented in ``docs/formats.md`` ("Robot YAML").
"""

from __future__ import annotations

import importlib.resources
import math
from collections.abc import Mapping
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np
import pinocchio as pin
import yaml

from extraction.io_read import unreadable
from extraction.io_yaml import load_yaml

from ..errors import InvalidConfig
from ..frames import frame_id
from ..urdf_file import build_urdf_model, mimic_joints
from ..urdf_file import soft_limits as urdf_soft_limits
from .model import RobotModel, _pose_se3
from .urdf import _place_in_world, _reduced_model, _urdf_limits, find_urdf

#: The world frame at base_pose [0, 0, 0] when the YAML names no ``base_frame``.
DEFAULT_BASE_FRAME = "base_link"
#: The robot :func:`load_robot` loads when given no file.
DEFAULT_ROBOT = "pr2"
#: Keys a robot YAML file must have.
REQUIRED_KEYS = ("urdf", "srdf", "arm_joints", "tool_mount", "footprint", "limits")
#: Keys allowed at the top level of a robot YAML file.
ROBOT_KEYS = frozenset(
    {
        *REQUIRED_KEYS,
        "name",
        "base_frame",
        "fixed_joints",
        "torso_joint",
        "base_pose",
        "rest",
        "workspace",
    }
)
#: Keys of ``tool_mount``.
MOUNT_KEYS = frozenset({"frame", "offset"})
#: Largest plausible footprint side [m]: larger is probably millimetres.
MAX_FOOTPRINT = 5.0
#: Smallest plausible velocity [rad/s], acceleration [rad/s^2] and jerk [rad/s^3] limits
#: (after ``velocity_scale``). Far below any arm's (the bundled ones: 0.5-3 rad/s, 1.5-4
#: rad/s^2, 15-40 rad/s^3); under them a plan takes hours and its 1 kHz proof tens of GB
#: (a UR5 with a jerk limit of 1e-3 rad/s^3 plans 6000 s in 1.8 GB, 1e-5 never ends).
MIN_LIMITS = {"velocity": 0.01, "acceleration": 0.01, "jerk": 1.0}
#: Keys allowed under ``limits``.
LIMIT_KEYS = frozenset(
    {"acceleration", "jerk", "velocity", "velocity_scale", "position_margin", "soft_limits"}
)


def _vector(
    data: dict,
    key: str,
    n: int,
    joints: tuple[str, ...],
    source: str | None,
    *,
    positive: bool,
    prefix: str = "",
) -> np.ndarray:
    """A per-joint list under ``key`` as shape (n,); InvalidConfig names field and joint."""
    value = data.get(key)
    key = prefix + key
    if not isinstance(value, list | tuple) or len(value) != n:
        got = len(value) if isinstance(value, list | tuple) else repr(value)
        raise InvalidConfig(
            f"expected a list of {n} numbers (one per arm joint), got {got}",
            source=source,
            field=key,
        )
    out = np.empty(n)
    for i, v in enumerate(value):
        try:
            out[i] = float(v)
        except (TypeError, ValueError):
            raise InvalidConfig(
                f"joint '{joints[i]}': not a number: {v!r}", source=source, field=key
            ) from None
        if not math.isfinite(out[i]) or (positive and out[i] <= 0.0):
            raise InvalidConfig(
                f"joint '{joints[i]}': must be {'positive and ' if positive else ''}"
                f"finite, got {out[i]}",
                source=source,
                field=key,
            )
    return out


def bundled_robots() -> tuple[str, ...]:
    """Names of the robots shipped in ``planner.robots`` (their YAML stems), sorted."""
    files = importlib.resources.files("planner.robots").iterdir()
    return tuple(
        sorted(f.name[:-5] for f in files if f.name.endswith(".yaml") and f.name != "tools.yaml")
    )


def looks_like_a_robot_name(spec: str) -> bool:
    """True when ``spec``, not a bundled robot's name, is not a YAML file name either (no
    ``.yaml`` or ``.yml``): a missing one is then told the bundled names."""
    return Path(spec).suffix not in (".yaml", ".yml")


def unknown_robot(name: str) -> str:
    """The message for a robot ``name`` that is neither bundled nor a file (``--robot``
    and a jobs file's ``robot`` say the same)."""
    return f"no bundled robot {name!r} (bundled: {', '.join(bundled_robots())}) and no such file"


def robot_source(spec: str | Path | None) -> tuple[str, str, Path | None]:
    """(source name, YAML text, folder for relative paths) of a robot name or file.

    Args:
        spec: a bundled robot's name (``pr2``, ``panda``, ``ur5``), a YAML file path, or
            ``None`` for :data:`DEFAULT_ROBOT`.

    Raises:
        InvalidConfig: no such bundled robot or file, or the file cannot be read.
    """
    name = DEFAULT_ROBOT if spec is None else str(spec)
    if name in bundled_robots():
        res = importlib.resources.files("planner.robots") / f"{name}.yaml"
        return f"planner.robots/{name}.yaml", res.read_text(), None
    path = Path(name)
    if looks_like_a_robot_name(name) and not path.exists():
        raise InvalidConfig(unknown_robot(name), source=name, field="robot")
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise InvalidConfig("file not found", source=name) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InvalidConfig(unreadable(exc), source=name) from None
    return name, text, path.resolve().parent


def _read_yaml(spec: str | Path | None) -> tuple[dict, str, Path | None]:
    """(mapping, source name, folder) of a robot YAML; InvalidConfig on I/O or syntax errors."""
    source, text, folder = robot_source(spec)
    try:
        data = load_yaml(text)
    except yaml.YAMLError:
        raise InvalidConfig("malformed YAML", source=source) from None
    except RecursionError:
        raise InvalidConfig("not a robot file: YAML nested too deeply", source=source) from None
    except ValueError as exc:  # an integer of over 4300 digits (Python's conversion limit)
        raise InvalidConfig(f"unreadable number: {str(exc).split(';')[0]}", source=source) from None
    if not isinstance(data, dict):
        raise InvalidConfig("expected a mapping", source=source)
    unknown = sorted(str(k) for k in set(data) - ROBOT_KEYS)  # keys of any YAML type
    missing = [key for key in REQUIRED_KEYS if key not in data]
    if missing:  # first: a surface or tools file given as a robot lacks them all
        also = f"; unknown key(s) {', '.join(unknown)}" if unknown else ""
        raise InvalidConfig(
            f"{'not a robot file: ' if len(missing) == len(REQUIRED_KEYS) else ''}"
            f"missing required key(s) {', '.join(missing)}{also}",
            source=source,
            field=missing[0],
        )
    if unknown:
        raise InvalidConfig(f"unknown key(s) {unknown}", source=source, field=unknown[0])
    return data, source, folder


def _mount(data: dict, source: str) -> tuple[str, np.ndarray]:
    """(flange frame, mounting point M in the flange frame [x, y, z, qx, qy, qz, qw])."""
    mount = data["tool_mount"]
    if not isinstance(mount, dict):
        raise InvalidConfig(
            "expected a mapping with 'frame' and 'offset'", source=source, field="tool_mount"
        )
    unknown = set(mount) - MOUNT_KEYS
    if unknown:
        raise InvalidConfig(
            f"unknown key(s) {sorted(unknown)}",
            source=source,
            field=f"tool_mount.{sorted(unknown)[0]}",
        )
    if not isinstance(mount.get("frame"), str):
        raise InvalidConfig("expected a frame name", source=source, field="tool_mount.frame")
    raw = mount.get("offset", [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])
    ok = isinstance(raw, list | tuple) and len(raw) == 7
    ok = ok and all(isinstance(v, int | float) and not isinstance(v, bool) for v in raw)
    offset = np.asarray(raw, dtype=float) if ok else np.zeros(7)
    if not ok or not np.all(np.isfinite(offset)) or abs(np.linalg.norm(offset[3:]) - 1.0) > 1e-3:
        raise InvalidConfig(
            f"expected [x, y, z, qx, qy, qz, qw] with a unit quaternion, got {raw!r}",
            source=source,
            field="tool_mount.offset",
        )
    offset[3:] /= np.linalg.norm(offset[3:])
    return mount["frame"], offset


#: Fewest arm joints the tracking's tasks need (contact, two along the surface, two of
#: tilt; a uni-directional tool's yaw takes a sixth, or the IK reports it unreachable).
MIN_ARM_JOINTS = 5
#: Farthest plausible ``workspace`` corner from the base [m]: farther is probably mm.
MAX_WORKSPACE = 10.0


def _workspace(data: dict, source: str) -> np.ndarray | None:
    """The ``workspace`` corner [x, y, z] [m], shape (3,), or ``None`` when absent."""
    if "workspace" not in data:
        return None
    raw = data["workspace"]
    ok = isinstance(raw, list | tuple) and len(raw) == 3
    ok = ok and all(isinstance(v, int | float) and not isinstance(v, bool) for v in raw)
    corner = np.asarray(raw, dtype=float) if ok else np.full(3, np.nan)
    if not np.all(np.isfinite(corner)):
        raise InvalidConfig(
            f"expected [x, y, z] in metres, got {raw!r}", source=source, field="workspace"
        )
    if float(np.max(np.abs(corner))) > MAX_WORKSPACE:
        raise InvalidConfig(
            f"{corner.tolist()} is farther than {MAX_WORKSPACE} m from the base; give metres",
            source=source,
            field="workspace",
        )
    return corner


def _footprint(data: dict, source: str) -> np.ndarray:
    """The base footprint [length along base x, width along base y], shape (2,) [m]."""
    raw = data["footprint"]
    ok = isinstance(raw, list | tuple) and len(raw) == 2
    ok = ok and all(isinstance(v, int | float) and not isinstance(v, bool) for v in raw)
    size = np.asarray(raw, dtype=float) if ok else np.zeros(2)
    if not ok or not np.all(np.isfinite(size)) or np.any(size <= 0.0):
        raise InvalidConfig(
            f"expected [length, width] in metres, both positive, got {raw!r}",
            source=source,
            field="footprint",
        )
    if np.any(size > MAX_FOOTPRINT):
        raise InvalidConfig(
            f"{size.tolist()} is larger than {MAX_FOOTPRINT} m; give metres",
            source=source,
            field="footprint",
        )
    return size


def _yaml_limits(
    limits: Any,
    names: tuple[str, ...],
    urdf_velocity: np.ndarray,
    ranges: np.ndarray,
    source: str,
    soft: Mapping[str, tuple[float, float]] = MappingProxyType({}),
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """(velocity, acceleration, jerk, position margin) from ``limits``; may only tighten.
    ``ranges``: each joint's position range [rad or m], narrowed to ``soft`` (the soft
    limits held, by joint name; for messages)."""
    n = len(names)
    if not isinstance(limits, dict):
        raise InvalidConfig("expected a mapping", source=source, field="limits")
    unknown = set(limits) - LIMIT_KEYS
    if unknown:
        raise InvalidConfig(
            f"unknown key(s) {sorted(unknown)}", source=source, field=f"limits.{sorted(unknown)[0]}"
        )
    acc = _vector(limits, "acceleration", n, names, source, positive=True, prefix="limits.")
    jerk = _vector(limits, "jerk", n, names, source, positive=True, prefix="limits.")
    velocity = urdf_velocity.copy()
    if "velocity" in limits:
        velocity = _vector(limits, "velocity", n, names, source, positive=True, prefix="limits.")
        for i in np.flatnonzero(velocity > urdf_velocity):
            raise InvalidConfig(
                f"joint '{names[i]}': {velocity[i]} rad/s is looser than the "
                f"URDF limit {urdf_velocity[i]} rad/s",
                source=source,
                field="limits.velocity",
            )
    scale = limits.get("velocity_scale", 1.0)
    if not isinstance(scale, int | float) or not (0.0 < float(scale) <= 1.0):
        raise InvalidConfig(
            f"must be in (0, 1] (it may only tighten the URDF), got {scale!r}",
            source=source,
            field="limits.velocity_scale",
        )
    margin = limits.get("position_margin", 0.0)
    if not isinstance(margin, int | float) or not (0.0 <= float(margin)):
        raise InvalidConfig(
            f"must be a non-negative angle [rad], got {margin!r}",
            source=source,
            field="limits.position_margin",
        )
    for i in np.flatnonzero(2.0 * float(margin) >= ranges):
        inside = (
            f" of its URDF soft limits' {ranges[i]:.4g} (limits.soft_limits: false plans to "
            "its <limit>)"
            if names[i] in soft
            else ""
        )
        raise InvalidConfig(
            f"joint '{names[i]}': margin {margin} leaves no range{inside}",
            source=source,
            field="limits.position_margin",
        )
    velocity = velocity * float(scale)
    for key, values in (("velocity", velocity), ("acceleration", acc), ("jerk", jerk)):
        for i in np.flatnonzero(values < MIN_LIMITS[key]):
            what = "velocity (URDF x velocity_scale)" if key == "velocity" else key
            raise InvalidConfig(
                f"joint '{names[i]}': {what} limit {values[i]:.3g} is under the plausible "
                f"{MIN_LIMITS[key]} (SI units: rad, s)",
                source=source,
                field=f"limits.{key}",
            )
    return velocity, acc, jerk, float(margin)


def honoured_soft_limits(
    limits: Any, urdf: Path, source: str
) -> tuple[bool, Mapping[str, tuple[float, float]]]:
    """(``limits.soft_limits``, the URDF's safety-controller soft limits the planner holds
    by joint name [rad or m]): every ``<safety_controller>`` soft range of the URDF when
    the setting is true (the default; see :func:`planner.urdf_file.soft_limits`), none
    when it is false.

    Raises:
        InvalidConfig: ``limits.soft_limits`` is not a boolean, or a soft range of the URDF
            is one-sided or out of order (naming the joint).
    """
    honour = limits.get("soft_limits", True) if isinstance(limits, dict) else True
    if not isinstance(honour, bool):
        raise InvalidConfig(
            f"expected true or false, got {honour!r}", source=source, field="limits.soft_limits"
        )
    if not honour:
        return False, MappingProxyType({})
    try:
        return True, urdf_soft_limits(urdf)
    except InvalidConfig as exc:
        raise InvalidConfig(exc.message, source=source, field="urdf") from None


def _require_locked_inside(
    full: pin.Model,
    names: tuple[str, ...],
    fixed: Mapping[str, float],
    soft: Mapping[str, tuple[float, float]],
    urdf: Path,
    source: str,
    torso_set: str | None,
) -> None:
    """Refuse a joint that does not move outside the soft limits held: a held one
    (``fixed_joints``, or ``torso_set``, the torso joint when ``--torso`` set it), or one that is
    neither moved nor held and so stays at Pinocchio's neutral, 0 (the PR2's left elbow and
    wrist flex, and its torso, are outside at 0). A PR2's safety controller would move it.
    Mimic followers, which follow their leaders, are not judged.

    Raises:
        InvalidConfig: naming the joint, its soft limits and ``fixed_joints`` (or
            ``torso``).
    """
    followers = {f for f, _ in mimic_joints(urdf)}
    neutral = pin.neutral(full)
    for i, name in enumerate(full.names):
        if i == 0 or name in names or name in followers or name not in soft:
            continue
        if full.joints[i].nq != 1:
            continue
        lo, hi = soft[name]
        held = name in fixed
        value = fixed[name] if held else float(neutral[full.joints[i].idx_q])
        if lo <= value <= hi:
            continue
        where = (
            f"joint '{name}': {value} outside its URDF soft limits [{lo:.10g}, {hi:.10g}]"
            if held
            else f"joint '{name}' is left at its neutral {value:g}, outside its URDF soft "
            f"limits [{lo:g}, {hi:g}]"
        )
        advice = "hold it inside" if held else "hold it inside them in fixed_joints"
        raise InvalidConfig(
            f"{where} (<safety_controller>, which pushes a joint back inside them); "
            f"{advice}, or set limits.soft_limits: false",
            source=source,
            field="torso" if name == torso_set else "fixed_joints",
        )


def load_robot(
    path: str | Path | None = None, *, torso: float | None = None, base_pose: Any = None
) -> RobotModel:
    """Read a robot YAML and build its model.

    Args:
        path: a bundled robot's name (``pr2``, ``panda``, ``ur5``; see
            :func:`bundled_robots`), a YAML file, or ``None`` for :data:`DEFAULT_ROBOT`.
        torso: held value of the YAML's ``torso_joint`` [m], overriding ``fixed_joints``.
        base_pose: [x, y, yaw] (m, m, rad), overriding the YAML's ``base_pose``.

    Raises:
        InvalidConfig: naming the file, the field and, for per-joint values, the joint.
    """
    data, source, folder = _read_yaml(path)
    files = {}
    for key in ("urdf", "srdf"):
        if not isinstance(data[key], str):
            raise InvalidConfig("expected a file name", source=source, field=key)
        try:
            files[key] = find_urdf(data[key], folder, key)
        except InvalidConfig as exc:
            raise InvalidConfig(str(exc).split(": ", 1)[-1], source=source, field=key) from None
    full = build_urdf_model(files["urdf"], source=source, field="urdf")
    holds_soft, soft = honoured_soft_limits(data.get("limits"), files["urdf"], source)
    reduced, names, fixed = _reduced_model(full, data, torso, source)
    if len(names) < MIN_ARM_JOINTS:
        raise InvalidConfig(
            f"{len(names)} arm joint(s); the tasks need at least {MIN_ARM_JOINTS} (contact, "
            "two along the surface, two of tilt)",
            source=source,
            field="arm_joints",
        )
    for joint, leader in mimic_joints(files["urdf"]):
        if joint in names or leader in names:
            raise InvalidConfig(
                f"'{joint}' mimics '{leader}' in the URDF: an arm with mimic joints is not "
                "supported (the plan would move them apart)",
                source=source,
                field="arm_joints",
            )
    torso_set = None if torso is None else data.get("torso_joint")
    _require_locked_inside(full, names, fixed, soft, files["urdf"], source, torso_set)
    base_frame = str(data.get("base_frame", DEFAULT_BASE_FRAME))
    pose = _place_in_world(
        reduced,
        data.get("base_pose", [0.0, 0.0, 0.0]) if base_pose is None else base_pose,
        base_frame,
        source,
    )
    flange, mount = _mount(data, source)
    if not reduced.existFrame(flange):
        raise InvalidConfig(
            f"frame '{flange}' is not in the URDF", source=source, field="tool_mount.frame"
        )
    torso_joint = data.get("torso_joint")
    if torso_joint is not None and torso_joint not in fixed:
        raise InvalidConfig(
            f"'{torso_joint}' must be one of fixed_joints, which holds its value",
            source=source,
            field="torso_joint",
        )
    lower, upper, urdf_velocity, continuous = _urdf_limits(reduced, names, soft)
    for i in np.flatnonzero(~(urdf_velocity > 0.0)):
        raise InvalidConfig(
            f"joint '{names[i]}': the URDF's velocity limit is {urdf_velocity[i]}; an arm "
            "joint needs a positive one",
            source=source,
            field="urdf",
        )
    velocity, acc, jerk, margin = _yaml_limits(
        data["limits"], names, urdf_velocity, upper - lower, source, soft
    )
    for i in np.flatnonzero(~np.isfinite(velocity)):
        # a URDF joint without <limit velocity=...> (a continuous joint may have no
        # <limit> at all): Pinocchio reads an infinite limit, which nothing can time
        raise InvalidConfig(
            f"joint '{names[i]}': the URDF gives no velocity limit (no <limit velocity=...>); "
            "state every arm joint's in limits.velocity [rad/s]",
            source=source,
            field="limits.velocity",
        )
    if "rest" in data:
        rest = _vector(data, "rest", len(names), names, source, positive=False)
    else:
        rest = np.where(continuous, 0.0, 0.5 * (np.nan_to_num(lower) + np.nan_to_num(upper)))
    for i in np.flatnonzero(~continuous & ((rest < lower) | (rest > upper))):
        which = "its URDF soft limits " if names[i] in soft else ""
        raise InvalidConfig(
            f"joint '{names[i]}': {rest[i]} outside {which}[{lower[i]:g}, {upper[i]:g}]",
            source=source,
            field="rest",
        )
    inside = ~continuous & ((rest < lower + margin) | (rest > upper - margin))
    for i in np.flatnonzero(inside):
        which = "URDF soft limits" if names[i] in soft else "URDF limits"
        raise InvalidConfig(
            f"joint '{names[i]}': {rest[i]} is within limits.position_margin ({margin:g} rad) "
            f"of its {which} [{lower[i]:g}, {upper[i]:g}], where the planner keeps every "
            f"waypoint out; move it inside [{lower[i] + margin:g}, {upper[i] - margin:g}] "
            "or lower the margin",
            source=source,
            field="rest",
        )
    return RobotModel(
        name=str(data.get("name", "robot")),
        urdf=str(data["urdf"]),
        srdf=str(data["srdf"]),
        urdf_path=files["urdf"],
        srdf_path=files["srdf"],
        source=source,
        joint_names=names,
        flange_frame=flange,
        mount=mount,
        base_frame=base_frame,
        footprint=_footprint(data, source),
        workspace=_workspace(data, source),
        lower=lower,
        upper=upper,
        continuous=continuous,
        velocity=velocity,
        acceleration=acc,
        jerk=jerk,
        position_margin=margin,
        rest=rest,
        base_pose=pose,
        torso_joint=None if torso_joint is None else str(torso_joint),
        torso=float(fixed.get(str(torso_joint), 0.0)),
        fixed_joints=fixed,
        soft_limits=soft,
        holds_soft_limits=holds_soft,
        model=reduced,
        flange_frame_id=frame_id(reduced, flange),
        _neutral=pin.neutral(reduced),
        _mount_se3=_pose_se3(mount),
    )
