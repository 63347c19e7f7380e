"""JointPath: shapes, read-only arrays, and the stroke / transition segments for timing."""

from __future__ import annotations

import numpy as np
import pytest

from planner.joint_path import JointPath

NAMES = tuple(f"j{i}" for i in range(7))


def _path():
    stroke = np.array([0, 0, 0, -1, -1, 1, 1, 1, -1, 2, 2])
    n = stroke.size
    return JointPath(
        NAMES, np.arange(n * 7, dtype=float).reshape(n, 7), np.arange(n), stroke >= 0, stroke
    )


def test_segments_alternate_and_share_end_samples():
    jp = _path()
    segs = jp.segments()
    assert [(s.kind, s.stroke, s.start, s.stop) for s in segs] == [
        ("stroke", 0, 0, 3),
        ("transition", -1, 2, 6),
        ("stroke", 1, 5, 8),
        ("transition", -1, 7, 10),
        ("stroke", 2, 9, 11),
    ]
    sub = jp.segment(segs[1])
    assert len(sub) == 4 and sub.contact.tolist() == [True, False, False, True]
    np.testing.assert_array_equal(sub.angles, jp.angles[2:6])


def test_shapes_are_validated_and_arrays_read_only():
    jp = _path()
    with pytest.raises(ValueError):
        jp.angles[0, 0] = 1.0
    with pytest.raises(ValueError, match="shapes"):
        JointPath(NAMES, np.zeros((3, 6)), np.arange(3), np.ones(3, bool), np.zeros(3, int))
    with pytest.raises(ValueError, match="shapes"):
        JointPath(NAMES, np.zeros((3, 7)), np.arange(2), np.ones(3, bool), np.zeros(3, int))
