"""Reading a URDF file into a Pinocchio model, with one-line errors and a quiet stderr.

Pinocchio's URDF parser (urdfdom, tinyxml2) prints its XML errors straight to the
process's stderr before it raises. :func:`build_urdf_model` first parses the file with
Python's XML parser, so a malformed or empty file is an :class:`InvalidConfig` naming the
file and the line, and then builds the model with file descriptor 2 silenced, turning
Pinocchio's own error into one line. A leaf module (it imports only :mod:`planner.errors`),
shared by the robot package's modules (the checker reads URDFs on its own).
"""

from __future__ import annotations

import functools
import os
import sys
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pinocchio as pin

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
        raise InvalidConfig(
            f"Pinocchio cannot read the URDF {path}: {first}", source=source, field=field
        ) from None


@functools.lru_cache(maxsize=64)
def mimic_joints(urdf: Path) -> tuple[tuple[str, str], ...]:
    """(follower, leader) of every ``<mimic>`` joint of a URDF file, read as XML
    (Pinocchio builds a follower as a joint of its own); none when the file cannot be
    parsed (:func:`build_urdf_model` reports that)."""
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
