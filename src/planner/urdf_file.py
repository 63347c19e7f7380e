"""Reading a URDF file into a Pinocchio model, with one-line errors and a quiet stderr.

Pinocchio's URDF parser (urdfdom, tinyxml2) prints its XML errors straight to the
process's stderr before it raises. :func:`build_urdf_model` first parses the file with
Python's XML parser, so a malformed or empty file is an :class:`InvalidConfig` naming the
file and the line, and then builds the model with file descriptor 2 silenced, turning
Pinocchio's own error into one line. :func:`package_dirs` finds the folders its
``package://`` mesh URIs resolve against. A leaf module (it imports only
:mod:`planner.errors`), shared by the robot package's modules; the checker reads URDFs on
its own, and takes only the mesh folders from here (a file lookup, not a planning
assumption).
"""

from __future__ import annotations

import functools
import os
import re
import sys
import xml.etree.ElementTree as ET
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from types import MappingProxyType

import pinocchio as pin

from extraction.io_read import file_stamp

from .errors import InvalidConfig


@contextmanager
def silenced_stderr() -> Iterator[None]:
    """Send whatever native code writes to file descriptor 2 to /dev/null meanwhile."""
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError):  # no real stderr (e.g. captured): nothing to silence
        yield
        return
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 2)
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)


def check_urdf_xml(path: Path, *, source: str | None = None, field: str = "urdf") -> None:
    """Raise :class:`InvalidConfig` (naming ``source``, ``field``, the file and the line)
    unless ``path`` is a well-formed XML file whose root is ``<robot>``."""
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        line = exc.position[0] if exc.position else 0
        try:
            blank = not path.read_bytes().strip()
        except OSError:
            blank = False
        what = "empty" if blank else "malformed XML"
        raise InvalidConfig(
            f"URDF {path}: {what} (line {line})", source=source, field=field
        ) from None
    except OSError as exc:
        raise InvalidConfig(
            f"URDF {path}: cannot read: {exc.strerror or exc}", source=source, field=field
        ) from None
    if root.tag != "robot":
        raise InvalidConfig(
            f"URDF {path}: the root element is <{root.tag}>, expected <robot>",
            source=source,
            field=field,
        )


def build_urdf_model(path: Path, *, source: str | None = None, field: str = "urdf") -> pin.Model:
    """The full Pinocchio model of the URDF file ``path``.

    Raises:
        InvalidConfig: the file is missing, empty, not XML, not a ``<robot>``, or Pinocchio
            cannot build it (one line naming ``source``, ``field`` and the file).
    """
    check_urdf_xml(path, source=source, field=field)
    try:
        with silenced_stderr():
            return pin.buildModelFromUrdf(str(path))
    except (RuntimeError, ValueError) as exc:
        text = str(exc).strip()
        first = text.splitlines()[0] if text else type(exc).__name__
        fault = urdf_fault(path)
        raise InvalidConfig(
            f"Pinocchio cannot read the URDF {path}: {fault or first}", source=source, field=field
        ) from None


#: The xacro macro language's XML namespaces (both are in use): their elements are not URDF.
XACRO_NAMESPACES = ("{http://www.ros.org/wiki/xacro}", "{http://wiki.ros.org/xacro}")
#: URDF joint types that must have a ``<limit>`` with these attributes (the URDF spec).
LIMITED_JOINTS = {
    "revolute": ("lower", "upper", "velocity"),
    "prismatic": ("lower", "upper", "velocity"),
}


def urdf_fault(path: Path) -> str | None:
    """What makes a well-formed ``<robot>`` file one that Pinocchio's URDF parser refuses
    with a bare "does not contain a valid URDF model", when it is one of the usual: a
    xacro file not yet expanded (xacro elements, ``${...}`` expressions), or a revolute or
    prismatic joint without its ``<limit>`` or one of its attributes; else None."""
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError):
        return None
    for element in root.iter():
        expression = any("${" in str(v) for v in element.attrib.values())
        if str(element.tag).startswith(XACRO_NAMESPACES) or expression:
            return (
                "it is a xacro file (xacro elements or ${...} expressions): expand it first, "
                "'xacro FILE.urdf.xacro > robot.urdf', and name robot.urdf"
            )
    for joint in root.iter("joint"):
        need = LIMITED_JOINTS.get(str(joint.get("type")))
        if need is None:
            continue
        limit = joint.find("limit")
        missing = list(need) if limit is None else [a for a in need if a not in limit.attrib]
        if missing:
            what = "<limit>" if limit is None else f"<limit {'/'.join(missing)}=...>"
            return (
                f"joint '{joint.get('name')}' ({joint.get('type')}) has no {what}; a "
                f"{joint.get('type')} joint needs <limit lower=... upper=... velocity=...>"
            )
    return None


def mimic_joints(urdf: Path) -> tuple[tuple[str, str], ...]:
    """(follower, leader) of every ``<mimic>`` joint of a URDF file, read as XML
    (Pinocchio builds a follower as a joint of its own); none when the file cannot be
    parsed (:func:`build_urdf_model` reports that). Read again when the file changes."""
    return _mimic_joints(Path(urdf), file_stamp(urdf))


@functools.lru_cache(maxsize=64)
def _mimic_joints(urdf: Path, stamp: tuple | None) -> tuple[tuple[str, str], ...]:
    try:
        root = ET.parse(urdf).getroot()
    except (ET.ParseError, OSError):
        return ()
    pairs = []
    for joint in root.iter("joint"):
        mimic = joint.find("mimic")
        if mimic is not None and joint.get("name") and mimic.get("joint"):
            pairs.append((str(joint.get("name")), str(mimic.get("joint"))))
    return tuple(pairs)


def soft_limits(urdf: Path) -> Mapping[str, tuple[float, float]]:
    """(soft_lower_limit, soft_upper_limit) [rad or m] of every joint with position limits
    whose URDF ``<safety_controller>`` gives them, read as XML (Pinocchio does not read
    them); none when the file cannot be parsed (:func:`build_urdf_model` reports that).

    A PR2's safety controller pushes a joint back inside these, so a plan past them is
    not followed there. A controller with neither attribute (the PR2's continuous joints
    carry only ``k_velocity``) gives no soft range, and a continuous joint's are not read
    (ROS's controllers bound only joints with position limits).

    Raises:
        InvalidConfig: a controller gives one of the two (urdfdom reads the other as 0),
            or a lower limit not under the upper one, naming the URDF and the joint.

    Read again when the file changes.
    """
    return _soft_limits(Path(urdf), file_stamp(urdf))


@functools.lru_cache(maxsize=64)
def _soft_limits(urdf: Path, stamp: tuple | None) -> Mapping[str, tuple[float, float]]:
    try:
        root = ET.parse(urdf).getroot()
    except (ET.ParseError, OSError):
        return MappingProxyType({})
    out = {}
    for joint in root.findall("joint"):
        safety = joint.find("safety_controller")
        name = joint.get("name")
        if safety is None or not name or joint.get("type") == "continuous":
            continue
        given = [a for a in ("soft_lower_limit", "soft_upper_limit") if a in safety.attrib]
        if not given:
            continue
        if len(given) == 1:
            other = "soft_upper_limit" if given[0] == "soft_lower_limit" else "soft_lower_limit"
            raise InvalidConfig(
                f"{urdf}: joint '{name}': <safety_controller> gives {given[0]} but not "
                f"{other}, which ROS then reads as 0; give both (or set "
                "limits.soft_limits: false)",
                field="urdf",
            )
        try:
            lo = float(safety.get("soft_lower_limit", ""))
            hi = float(safety.get("soft_upper_limit", ""))
        except ValueError:
            raise InvalidConfig(
                f"{urdf}: joint '{name}': <safety_controller> soft limits are not numbers",
                field="urdf",
            ) from None
        if not lo < hi:
            raise InvalidConfig(
                f"{urdf}: joint '{name}': <safety_controller> soft_lower_limit {lo:g} is not "
                f"under soft_upper_limit {hi:g}; order them (or set limits.soft_limits: false)",
                field="urdf",
            )
        out[str(name)] = (lo, hi)
    return MappingProxyType(out)


#: A ``package://NAME/`` URI in a URDF.
_PACKAGE_URI = re.compile(r"package://([^/\"'\s]+)/")


def package_dirs(urdf: Path) -> list[str]:
    """Folders that the ``package://`` mesh URIs of ``urdf`` resolve against.

    For each package the URDF names, the nearest ancestor of the URDF holding a folder of
    that name; else, as ROS finds packages, the first folder of ``ROS_PACKAGE_PATH`` that
    holds it (or is it), or ``share`` of the first prefix of ``AMENT_PREFIX_PATH`` that
    holds it (a URDF that xacro wrote into /tmp). A URDF without package URIs gets its
    own folder (relative mesh paths).

    Raises:
        InvalidConfig: none of them holds a package it names.
    """
    folders: list[str] = []
    for name in sorted(set(_PACKAGE_URI.findall(urdf.read_text(encoding="utf-8")))):
        found = next((p for p in urdf.parents if (p / name).is_dir()), None)
        found = found or _ros_package_parent(name)
        if found is None:
            raise InvalidConfig(
                f"no ancestor of the URDF, no folder of ROS_PACKAGE_PATH and no share/ of "
                f"AMENT_PREFIX_PATH holds the mesh package '{name}' (set ROS_PACKAGE_PATH "
                "to the folder that holds it)",
                source=str(urdf),
                field="urdf",
            )
        folders.append(str(found))
    return folders or [str(urdf.parent)]


def _ros_package_parent(name: str) -> Path | None:
    """The folder holding package ``name`` by ROS's environment, or None."""
    for entry in filter(None, os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep)):
        folder = Path(entry)
        if (folder / name).is_dir():
            return folder
        if folder.name == name and folder.is_dir():
            return folder.parent
    for prefix in filter(None, os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)):
        share = Path(prefix) / "share"
        if (share / name).is_dir():
            return share
    return None
