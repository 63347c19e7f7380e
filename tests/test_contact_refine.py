"""Contact held between waypoints: the IK aims inside the check's band, and the planner
adds contact waypoints where the timed spline still bulges out of it
(``planner.contact_refine``, ``planner.pipeline.CONTACT_ROUNDS``). The plan is a
case of the randomized suite (``test_plan_robots``, seed 909) that ended in
``ContactNotHeld`` with the IK at the check's own 0.5 mm."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from conftest import sample_pattern
from extraction import Surface
from planner.check import check_plan
from planner.checks.tolerances import CheckTolerances
from planner.contact_refine import REFINE_SPAN, densify_contact
from planner.ik import IKParams
from planner.path import SurfacePath
from planner.pipeline import CONTACT_GATE, PlanOptions, plan_pattern, write_plan


def _path() -> SurfacePath:
    """Two strokes of 6 contact waypoints 5 mm apart, a lift between them."""
    x = np.arange(6) * 0.005
    pos = np.vstack(
        [
            np.column_stack([x, np.zeros(6), np.zeros(6)]),
            [[0.025, 0.02, 0.05]],
            np.column_stack([x[::-1], np.full(6, 0.04), np.zeros(6)]),
        ]
    )
    quat = Rotation.from_euler("z", np.linspace(0.0, 0.6, 13)[:, None]).as_quat(canonical=True)
    contact = np.array([True] * 6 + [False] + [True] * 6)
    stroke = np.array([0] * 6 + [-1] + [1] * 6)
    return SurfacePath(pos, quat, contact, stroke)


def test_midpoints_around_the_nearest_waypoint_within_its_stroke():
    path = _path()
    finer = densify_contact(path, np.array([0.0249, 0.0003, 0.0004]))  # near waypoint 5
    # intervals 2-3, 3-4, 4-5 of stroke 0; 5-6 leads to the lift and is left alone
    assert len(finer) == len(path) + 3
    assert finer.stroke.tolist() == [0] * 9 + [-1] + [1] * 6
    assert finer.contact.tolist() == [True] * 9 + [False] + [True] * 6
    np.testing.assert_allclose(finer.position[3], [0.0125, 0.0, 0.0])
    mid = Rotation.from_quat(finer.orientation[3]).as_euler("xyz")[2]
    assert mid == pytest.approx(0.5 * (0.1 + 0.15))  # slerp halfway between waypoints 2, 3
    np.testing.assert_array_equal(finer.position[[0, 1, 2, 4, 6, 8]], path.position[:6])
    np.testing.assert_array_equal(finer.position[9:], path.position[6:])


def test_span_and_no_contact():
    path = _path()
    far = densify_contact(path, np.array([0.0, 0.04, 0.0]), span=1)  # stroke 1's last
    assert len(far) == len(path) + 1 and far.stroke[-2] == 1
    assert REFINE_SPAN >= 1
    lifted = SurfacePath(path.position, path.orientation, np.zeros(13, bool), path.stroke)
    assert densify_contact(lifted, np.zeros(3)) is lifted


def test_the_ik_aims_inside_the_gate_the_check_judges():
    assert CONTACT_GATE == CheckTolerances().contact_distance
    assert IKParams().contact_tolerance < CONTACT_GATE


#: The surface of the suite's case 136 (Panda, level, squeegee; case 93, a PR2 on a
#: tilted surface with the duster, was alike): the timed path left the surface by
#: 0.58 mm between waypoints held at 0.28 and 0.34 mm.
CASES = {
    136: (
        "panda",
        "squeegee",
        Surface(
            (0.19203443616264645, 0.22593655619907804),
            (0.3688109623738193, -0.17204599391907033, 0.007921458536038928),
            -0.04071874685628363,
        ),
    ),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_a_plan_that_bulged_now_passes_the_check(case, tmp_path):
    robot, tool, surface = CASES[case]
    plan = plan_pattern(sample_pattern(tool), surface, PlanOptions(tool=tool, robot=robot))
    write_plan(plan, tmp_path / "p.json")
    report = check_plan(tmp_path / "p.json")
    assert report.passed, report.failed
    assert float(report["contact_distance"].value) <= CONTACT_GATE
