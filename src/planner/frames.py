"""Frame lookup by name in a Pinocchio model, as robot files name frames: a URDF may give
a joint and a link the same name (the Unitree Z1's ``gripperStator``), where
``Model.getFrameId(name)`` raises "Several frames match the filter"."""

from __future__ import annotations

import pinocchio as pin

__all__ = ["frame_id"]


def frame_id(model: pin.Model, name: str) -> int:
    """The id of the frame ``name``: the link's (a ``BODY`` frame) when there is one, else
    the one frame of that name (a fixed joint's, an operational frame). The caller checks
    ``model.existFrame(name)`` first."""
    if model.existFrame(name, pin.FrameType.BODY):
        return int(model.getFrameId(name, pin.FrameType.BODY))
    return int(model.getFrameId(name))
