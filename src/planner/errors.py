"""The one exception hierarchy of :mod:`planner`.

Each exception carries the data needed to act on it and an ``exit_code`` for
the command-line interface (see ``docs/formats.md``).
"""

from __future__ import annotations

import math
from typing import Any


class PlanningError(Exception):
    """Base class of every error raised by :mod:`planner`."""

    exit_code: int = 1


class InvalidConfig(PlanningError):
    """A robot, tool, surface or jobs file is malformed (exit 2).

    Attributes:
        message: what is wrong, without the file and field.
        source: the file, or ``None``.
        field: the key that is wrong, or ``None``.
    """

    exit_code = 2

    def __init__(
        self, message: str, *, source: str | None = None, field: str | None = None
    ) -> None:
        self.message = message
        self.source = source
        self.field = field
        where = [w for w in (source, None if field is None else f"field '{field}'") if w]
        super().__init__(f"{', '.join(where)}: {message}" if where else message)


class Infeasible(PlanningError):
    """The problem is well formed but cannot be solved within limits (exit 4)."""

    exit_code = 4


class UnreachableWaypoint(Infeasible):
    """A waypoint cannot be reached within joint limits and tolerances.

    Attributes:
        index: waypoint index in the surface path.
        stroke: stroke index (-1 on lifts and transfers).
        position: world position of the waypoint [m], shape (3,).
        joint: name of the binding joint, or ``None`` when it is out of reach.
        residual: remaining task error when the solver stopped [m or rad].
        bound: which bound of ``joint`` binds: ``"limit"`` (its position limit) or
            ``"velocity"`` (the tracking's per-step velocity bound, see
            ``IKParams.reference_speed``: reachable, but not at that speed).
    """

    def __init__(
        self,
        index: int,
        stroke: int,
        position: Any,
        *,
        joint: str | None = None,
        residual: float | None = None,
        detail: str = "",
        bound: str = "limit",
    ) -> None:
        self.index = int(index)
        self.stroke = int(stroke)
        self.position = tuple(float(v) for v in position)
        self.joint = joint
        self.residual = residual
        self.bound = bound
        pos = ", ".join(f"{v:.3f}" for v in self.position)
        msg = f"waypoint {self.index} (stroke {self.stroke}) at [{pos}] m is unreachable"
        if joint:
            what = "its velocity bound" if bound == "velocity" else "its limit"
            msg += f": joint '{joint}' at {what}"
        if residual is not None:
            msg += f" (residual {residual:.2e})"
        if detail:
            msg += f"; {detail}"
        super().__init__(msg)


class TimingInfeasible(Infeasible):
    """A path segment cannot be timed within the limits.

    Attributes:
        segment: index of the segment (stroke or transition).
        status: the time-parameterization library's status or message.
    """

    def __init__(self, segment: int, status: str) -> None:
        self.segment = int(segment)
        self.status = str(status)
        super().__init__(f"segment {segment} cannot be timed: {status}")


class CollisionUnavoidable(Infeasible):
    """Two collision objects (or one and the table) come closer than their margin.

    Raised when tracking cannot keep a pair of the planning scene at its required
    distance at a waypoint, or when a timed transition passes too close.

    Attributes:
        where: what was planned there ("waypoint 143 (stroke 2)", "transition 4 leg 1
            at t=0.52 s").
        links: the two link names (the table is ``"table"``).
        distance: the pair's signed distance there [m] (negative: the hulls overlap).
        required: the distance the pair must keep [m].
        index: the waypoint index, or ``None`` for a transition.
    """

    def __init__(
        self,
        where: str,
        links: tuple[str, str],
        distance: float,
        required: float,
        *,
        index: int | None = None,
        detail: str = "",
    ) -> None:
        self.where = where
        self.links = (str(links[0]), str(links[1]))
        self.distance = float(distance)
        self.required = float(required)
        self.index = None if index is None else int(index)
        msg = (
            f"{where}: collision: {self.links[0]} and {self.links[1]} are "
            f"{1e3 * self.distance:.1f} mm apart (they must keep {1e3 * self.required:.1f} mm)"
        )
        if detail:
            msg += f"; {detail}"
        super().__init__(msg)


class PositionLimitExceeded(Infeasible):
    """The timed trajectory passes a joint's position limit (the URDF's ``<limit>``, or its
    ``<safety_controller>`` soft limit where the robot file holds those), on a sample or on the
    check's reconstruction between samples, after the planner's rounds of a wider IK
    position margin (the IK holds every waypoint inside the limits less the margin; the
    timing's spline between waypoints can overshoot them).

    Attributes:
        joint: the joint's name.
        time: where [s].
        excess: how far past the limit [rad or m].
        margin: the IK's position margin of the last round [rad or m].
    """

    def __init__(
        self, joint: str, time: float, excess: float, margin: float, detail: str = ""
    ) -> None:
        self.joint = str(joint)
        self.time = float(time)
        self.excess = float(excess)
        self.margin = float(margin)
        super().__init__(
            f"joint '{joint}' passes its position limit by {excess:.2e} rad at "
            f"t={time:.3f} s, with the IK's position margin at {margin:.4g} rad"
            + (f"; {detail}" if detail else "")
            + " ("
            + (
                ""
                if detail
                else "set a wider limits.position_margin in the robot file, as the "
                "bundled robots' 0.02, or "
            )
            + "move the base or the surface so the arm works away from its joint limits)"
        )


class ContactSampleError(Infeasible):
    """A contact sample of the timed trajectory breaks one of the plan check's contact
    tolerances (:class:`ContactNotHeld`, :class:`ContactOutside`, :class:`ContactTilted`);
    the plan is refused rather than handed over (``cleanplan check`` would refuse it too).

    Attributes:
        sample: index of the worst contact sample in the timed trajectory.
        time: its time [s].
        distance: how far it is off: [m] from the plane or outside the rectangle, [rad]
            for a tilt (:attr:`amount` says it with its unit).
        tolerance: the tolerance it breaks, in the same unit.
    """

    #: (factor, unit) that :attr:`amount` shows ``distance`` in.
    shown_in: tuple[float, str] = (1e3, "mm")

    def __init__(
        self, sample: int, time: float, distance: float, tolerance: float, what: str
    ) -> None:
        self.sample = int(sample)
        self.time = float(time)
        self.distance = float(distance)
        self.tolerance = float(tolerance)
        super().__init__(
            f"contact sample {sample} at t={time:.2f} s is {self.amount} {what} "
            "(move the base or the surface so the arm works away from its joint limits)"
        )

    @property
    def amount(self) -> str:
        """``distance`` with its unit, e.g. ``"0.612 mm"``."""
        factor, unit = self.shown_in
        return f"{self.distance * factor:.3f} {unit}"


class ContactTilted(ContactSampleError):
    """The timed trajectory's contact frame tilts off the surface normal between
    waypoints that the IK holds within ``ik.tilt_tolerance`` of it, by more than the plan
    check's ``contact_tilt``."""

    shown_in = (180.0 / math.pi, "deg")

    def __init__(self, sample: int, time: float, angle: float, tolerance: float) -> None:
        super().__init__(
            sample,
            time,
            angle,
            tolerance,
            f"off the surface normal (the check's contact_tilt {math.degrees(tolerance):.3f} "
            "deg): the timed path turns between waypoints the IK holds near "
            "ik.tilt_tolerance",
        )


class ContactOutside(ContactSampleError):
    """The timed trajectory's contact point leaves the surface rectangle.

    The tiling keeps every contact waypoint inside the surface; the IK's in-plane error
    and the timing's spline between waypoints can carry a contact sample past its edge
    by more than the plan check's ``inside_tolerance``.
    """

    def __init__(self, sample: int, time: float, distance: float, tolerance: float) -> None:
        super().__init__(
            sample,
            time,
            distance,
            tolerance,
            f"outside the surface (the check's inside_tolerance {tolerance * 1e3:.3f} mm): "
            "the timed path overshoots a stroke's end at the surface's edge",
        )


class ContactNotHeld(ContactSampleError):
    """The timed trajectory leaves the surface between waypoints that the IK holds on it.

    The IK holds the contact point within ``ik.contact_tolerance`` of the surface plane at
    every contact waypoint; the timing's spline between two of them can bulge past the
    plan check's ``contact_distance`` (the tolerance judged here, larger by a margin)
    where the waypoints themselves are near theirs.
    """

    def __init__(self, sample: int, time: float, distance: float, tolerance: float) -> None:
        super().__init__(
            sample,
            time,
            distance,
            tolerance,
            f"from the surface (the check's contact_distance {tolerance * 1e3:.3f} mm): the "
            "timed path bulges between waypoints the IK holds near ik.contact_tolerance",
        )


#: Consecutive contact samples farther apart than this share of the tool's width are
#: sparse: the footprint swept along the chord between them cuts the corners of the path
#: the arm really follows, so the advice is a higher sample rate [-].
SPARSE_SAMPLES = 0.25


class CoverageShort(Infeasible):
    """The executed contact samples of a plan tiled over a whole surface cover less of it
    than the plan check's ``coverage_min``: the samples are too far apart for the tool's
    footprint swept between them to join up (a low ``--rate``).

    Attributes:
        coverage: the plan's executed coverage [-].
        minimum: the check's ``coverage_min`` [-].
        spacing: the largest distance between consecutive contact samples of a stroke,
            in the surface plane [m].
        width: the tool's width, the footprint's diameter [m].
    """

    def __init__(self, coverage: float, minimum: float, spacing: float, width: float) -> None:
        self.coverage = float(coverage)
        self.minimum = float(minimum)
        self.spacing = float(spacing)
        self.width = float(width)
        advice = (
            "raise the sample rate (--rate; a batch job's rate)"
            if spacing > SPARSE_SAMPLES * width
            else "the tiled path leaves part of the surface untouched"
        )
        super().__init__(
            f"the executed contact samples cover {coverage:.4f} of the surface, under the "
            f"check's coverage_min {minimum:g}: consecutive contact samples lie up to "
            f"{spacing * 1e3:.1f} mm apart for a {width * 1e3:.0f} mm wide tool ({advice})"
        )
