"""Every tolerance of the plan check, with its default and the reason for it."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from extraction.plain import plain

from ..errors import InvalidConfig


@dataclass(frozen=True)
class FiniteDifferenceTolerance:
    """How far a reported derivative may be from the finite difference of positions.

    At sample i the allowed error of each joint is
    ``relative * |reported| + jerk_factor * bound(J, h) + resolution term``, where
    ``bound`` is the exact worst-case error of the three-point difference for a motion
    whose jerk stays within J (h: the sample spacing [s]). J is the larger of the plan's
    jerk limit and the jerk the plan shows around the sample
    (:func:`planner.checks.finite_difference.local_jerk`, over windows overlapping the
    stencil): for the velocities, the accelerations' largest first divided difference;
    for the accelerations, twice the velocities' largest second divided difference (the
    column neither side of the comparison comes from, so a moved position or a changed
    velocity cannot raise its own tolerance). Strokes need not be jerk-limited
    (``timing.stroke_jerk=false``), and the plan itself says how smooth they are.

    - velocity, interior sample: ``J h1 h2 / 6`` (uniform: ``J h^2 / 6``);
      end sample (one-sided): ``J h1 (h1 + h2) / 6`` (uniform: ``J h^2 / 3``);
    - acceleration, interior: ``J (h1^2 + h2^2) / (3 (h1 + h2))`` (uniform: ``J h / 3``);
      end sample: ``J (2 h1 + h2) / 3`` (uniform: ``J h``).

    The resolution term covers positions written with a finite number of digits:
    ``position_resolution / h`` for velocities, ``4 position_resolution / h^2`` for
    accelerations.

    Attributes:
        relative: fraction of the reported value allowed on top [-].
        jerk_factor: multiple of the jerk-limited bound allowed [-]; 2 also covers the
            third difference's averaging (it sees 2/3 of a one-period jerk pulse).
    """

    relative: float
    jerk_factor: float


@dataclass(frozen=True)
class CheckTolerances:
    """Tolerances of :func:`planner.check.check_plan`.

    Attributes:
        contact_distance: contact samples lie within this of the surface plane [m];
            0.5 mm is well below a sponge's compliance and above IK residuals.
        tilt: angle between the contact-frame z axis and the surface normal on contact
            samples [rad]; 1 degree keeps a 0.1 m wide tool within 1 mm of flat.
        inside_tolerance: contact points may lie this far outside the rectangle [m];
            the same 0.5 mm as ``contact_distance``.
        above_tolerance: non-contact samples over the surface's footprint may lie at most
            this far below the plane [m]; the same allowance as contact samples get,
            since lifts start and end on the surface.
        above_footprint_margin: the footprint watched by ``above_tolerance`` is the
            rectangle grown by half the tool width plus this margin [m]; the tool can
            overlap the table while its contact point is within half its width of the
            edge. Samples farther out are ignored: the arm may pass below the table
            plane beside the table.
        table_depth: the table is a box whose top face is the surface rectangle and which
            extends this far below it [m]; 5 cm: a table top's thickness, and more than a
            link can move between two samples (1.5 m/s at 0.01 s), so no link crosses it
            unseen.
        table_penetration: the robot's collision objects (the gripper included; the tool
            is not in the URDF) may reach this far into the table [m]; 0.5 mm, the contact
            tolerance: the hulls contain the meshes (they err on the safe side), and a
            link 1 mm into the table fails.
        self_penetration: two objects of an SRDF-enabled pair may overlap this much [m];
            0.5 mm, as ``table_penetration``: round-off of touching objects is below it.
        position_margin: joints must stay this far inside the URDF position limits
            [rad or m]; 0 because the URDF limits are the hard requirement (the planner
            keeps its own margin, robots/pr2.yaml).
        sample_limit_factor: at the samples, |velocity| and |acceleration| may reach
            this multiple of the limit; 1 + 1e-9 absorbs the round-off of a plan timed
            exactly at its limits.
        limit_factor: on the dense resampling, the multiple of the limit allowed; 1.001
            allows the interpolant's own overshoot of 0.1 %.
        jerk_factor: the jerk between samples, |a_{i+1} - a_i| / h (the mean jerk over
            the interval, which a jerk-limited profile keeps within its limit), may reach
            this multiple of the robot's jerk limit where the plan claims jerk limits
            hold (transitions always; strokes when ``report.timings.jerk_limited``);
            1.001, as ``limit_factor``: a planner that proves its jerk within 0.1 % of
            the limit (cleanplan's timing does, at 1 kHz) must not be failed by the
            round-off of a stroke timed at it (20.011 against 20 rad/s^3 was seen).
        declared_limit_factor: the plan's own ``limits`` may reach this multiple of the
            robot file's; 1 + 1e-6 absorbs their rounding to 9 decimals.
        rest_velocity: at the first and last sample every |velocity| must be at most
            this [rad/s]: the plan starts and ends at rest; 1e-7 rad/s is under the float
            epsilon (1.19e-7) above which ros2_controllers' JointTrajectoryController
            refuses a trajectory whose last velocity is not zero, and far above the 9
            decimals of the file.
        rest_acceleration: the same for |acceleration| [rad/s^2].
        direction_tolerance: a uni-directional tool's working direction (the contact
            frame's x axis, projected on the surface) may deviate this much from the
            direction the contact point moves in [rad]; 15 degrees: a squeegee blade
            turned further smears instead of wiping.
        direction_min_speed: the working direction is checked on contact samples whose
            contact point moves at least this fast along the surface [m/s]; 1 cm/s
            leaves out the stops at stroke ends, where the direction of motion is
            undefined.
        direction_baseline: the direction of motion at a contact sample is the
            displacement of the contact point between the samples this far behind and
            ahead of it along the contact path [m]; 5 mm. A two-sample difference at
            1 cm/s spans 0.2 mm, over which the IK's sub-millimetre lateral tracking error
            alone turns the measured direction by 15 deg (0.05 mm sideways is 14 deg);
            over 10 mm the same error is 0.3 deg. Samples within this of a contact run's
            ends are not judged.
        match_distance: ``--surface`` / ``--tool`` / ``--robot`` agree with the plan when
            their lengths differ by at most this [m]; 1e-6 m: the plan writes 9 decimals.
        match_angle: ... and their angles by at most this [rad]; 1e-6 rad, likewise.
        fd_velocity: reported velocities vs the three-point difference of positions;
            1e-3 relative and twice the jerk-limited bound
            (:class:`FiniteDifferenceTolerance`; ``relative`` in [0, 1], ``jerk_factor``
            in [0, 10]). Set as ``--set fd_velocity=relative=0.002,jerk_factor=3``; a
            key left out keeps its default.
        fd_acceleration: reported accelerations vs the second difference of positions;
            same reasoning, and set the same way.
        position_resolution: the precision positions are assumed written with [rad];
            1e-9 rad is far below any encoder and far above double round-off.
        period: the sample period the plan must keep [s]; ``None`` infers it as the
            mean spacing, the duration over the spacings (docs/formats.md: a fixed
            period, default 0.01 s). When every spacing is within ``period_tolerance`` of
            it, the derivative checks (resampling, jerk, finite differences) read the
            samples on that exact grid, so that stamps rounded to a microsecond do not
            turn into acceleration (a 0.1 us error on a 10 ms spacing is 4 % of a PR2
            joint's acceleration limit in the second difference).
        period_tolerance: largest deviation of a spacing from the period [s]; 1 us
            accepts times written with 6 decimals.
        geometry_period: the contact, direction, position-limit, table and self-clearance
            checks also judge the quintic reconstruction between samples farther apart
            than this, every this many seconds [s]; 0.01 s: a plan at 100 Hz or faster is
            judged at its samples, and a slower one where a controller interpolating it
            moves (a 2 Hz plan's samples 0.5 s apart can hide a plunge into the table).
        resample_rate: rate of the dense resampling [Hz]; 1 kHz is the PR2's
            controller rate.
        coverage_resolution: cell size of the coverage raster [m]; 2 mm is fine against
            tool widths of 0.09-0.25 m.
        coverage_min: the covered fraction of the surface must reach it [-]; 0.97: the
            planner tiles to cover the whole surface, and 3 % allows the raster's own
            edge effects and the corners a round footprint leaves.
        coverage_shortfall: the measured coverage may fall short of the plan's reported
            ``report.coverage`` by at most this [-]; 0.005: the planner measures the same
            disc swept along the same samples with its own code, and only the two rasters'
            cell counts differ (rounded against rounded up), far less than that.
        duration_mismatch: the plan's ``report.duration`` may differ from the time of its
            last sample by at most this [s]; 1 us, as ``period_tolerance`` (the planner
            writes both rounded the same way, so they are equal).
    """

    contact_distance: float = 0.0005
    tilt: float = math.radians(1.0)
    inside_tolerance: float = 0.0005
    above_tolerance: float = 0.0005
    above_footprint_margin: float = 0.0
    table_depth: float = 0.05
    table_penetration: float = 0.0005
    self_penetration: float = 0.0005
    position_margin: float = 0.0
    sample_limit_factor: float = 1.0 + 1e-9
    limit_factor: float = 1.001
    jerk_factor: float = 1.001
    declared_limit_factor: float = 1.0 + 1e-6
    rest_velocity: float = 1e-7
    rest_acceleration: float = 1e-6
    direction_tolerance: float = math.radians(15.0)
    direction_min_speed: float = 0.01
    direction_baseline: float = 0.005
    match_distance: float = 1e-6
    match_angle: float = 1e-6
    fd_velocity: FiniteDifferenceTolerance = field(
        default_factory=lambda: FiniteDifferenceTolerance(relative=1e-3, jerk_factor=2.0)
    )
    fd_acceleration: FiniteDifferenceTolerance = field(
        default_factory=lambda: FiniteDifferenceTolerance(relative=1e-3, jerk_factor=2.0)
    )
    position_resolution: float = 1e-9
    period: float | None = None
    period_tolerance: float = 1e-6
    geometry_period: float = 0.01
    resample_rate: float = 1000.0
    coverage_resolution: float = 0.002
    coverage_min: float = 0.97
    coverage_shortfall: float = 0.005
    duration_mismatch: float = 1e-6

    def __post_init__(self) -> None:
        for name, (low, high, closed) in RANGES.items():
            value = getattr(self, name)
            if value is None and name == "period":
                continue
            ok = isinstance(value, int | float) and not isinstance(value, bool)
            ok = ok and math.isfinite(value) and value <= high
            ok = ok and (value >= low if closed else value > low)
            if not ok:
                bracket = "[" if closed else "("
                raise InvalidConfig(
                    f"must be in {bracket}{low:g}, {high:g}], got {plain(value)}", field=name
                )
        for name in ("fd_velocity", "fd_acceleration"):
            spec = getattr(self, name)
            if not isinstance(spec, FiniteDifferenceTolerance):
                raise InvalidConfig(
                    f"must be a FiniteDifferenceTolerance, got {spec!r}", field=name
                )
            for key, (low, high) in FD_RANGES.items():
                value = getattr(spec, key)
                ok = isinstance(value, int | float) and not isinstance(value, bool)
                if not (ok and math.isfinite(value) and low <= value <= high):
                    raise InvalidConfig(
                        f"{key} must be in [{low:g}, {high:g}], got {plain(value)}", field=name
                    )


#: The range of every scalar tolerance: (low, high, low included). Lengths and angles
#: are non-negative, factors at least 1, rates and resolutions positive and bounded, so
#: that ``--set`` cannot switch a check off (an infinite factor) or ask for absurd work
#: (a resampling at 1e7 Hz; see also :data:`planner.checks.resample.MAX_RESAMPLED`).
RANGES: dict[str, tuple[float, float, bool]] = {
    "contact_distance": (0.0, 0.1, True),
    "tilt": (0.0, math.pi, True),
    "inside_tolerance": (0.0, 0.1, True),
    "above_tolerance": (0.0, 0.1, True),
    "above_footprint_margin": (0.0, 1.0, True),
    "table_depth": (0.0, 10.0, False),
    "table_penetration": (0.0, 1.0, True),
    "self_penetration": (0.0, 1.0, True),
    "position_margin": (0.0, 1.0, True),
    "sample_limit_factor": (1.0, 10.0, True),
    "limit_factor": (1.0, 10.0, True),
    "jerk_factor": (1.0, 10.0, True),
    "declared_limit_factor": (1.0, 10.0, True),
    "rest_velocity": (0.0, 1.0, True),
    "rest_acceleration": (0.0, 10.0, True),
    "direction_tolerance": (0.0, math.pi, True),
    "direction_min_speed": (0.0, 10.0, True),
    "direction_baseline": (0.0, 1.0, False),
    "match_distance": (0.0, 1.0, True),
    "match_angle": (0.0, math.pi, True),
    "position_resolution": (0.0, 1e-3, True),
    "period": (0.0, 10.0, False),
    "period_tolerance": (0.0, 1.0, True),
    "geometry_period": (1e-4, 1.0, True),
    "resample_rate": (0.0, 100_000.0, False),
    "coverage_resolution": (1e-4, 1.0, True),
    "coverage_min": (0.0, 1.0, True),
    "coverage_shortfall": (0.0, 1.0, True),
    "duration_mismatch": (0.0, 1.0, True),
}

#: The range of both keys of ``fd_velocity`` and ``fd_acceleration``
#: (:class:`FiniteDifferenceTolerance`), ends included: a relative allowance of more than
#: the reported value itself, or more than 10 jerk-limited bounds, switches the check off.
FD_RANGES: dict[str, tuple[float, float]] = {"relative": (0.0, 1.0), "jerk_factor": (0.0, 10.0)}
