"""Inputs of the timing stage: joint limits, stroke paths, transitions, parameters.

Notation: ``n`` is the number of arm joints (7 on the PR2), ``N`` the number of
waypoints of a stroke, ``M`` the number of via points of a transition,
``s`` the contact point's cumulative arc length along the surface [m].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InvalidConfig
from ..validation import require_in_ranges, require_positive


def _vector(name: str, value: object, n: int | None = None) -> np.ndarray:
    """A read-only finite float vector, shape (n,); InvalidConfig naming ``name`` otherwise."""
    arr = np.array(value, dtype=float)
    if arr.ndim != 1 or (n is not None and arr.shape[0] != n):
        want = f"({n},)" if n is not None else "(n,)"
        raise InvalidConfig(f"must have shape {want}, got {arr.shape}", field=name)
    if not np.all(np.isfinite(arr)):
        raise InvalidConfig(f"contains NaN or Inf: {arr.tolist()}", field=name)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class Limits:
    """Per-joint kinematic limits, in ``joint_names`` order.

    Attributes:
        joint_names: the joints, shape (n,).
        velocity: |qd| bound, shape (n,) [rad/s].
        acceleration: |qdd| bound, shape (n,) [rad/s^2].
        jerk: |qddd| bound, shape (n,) [rad/s^3]: Ruckig's on transitions; on strokes
            the box filter's window and the dense proof (toppra 0.6 has no jerk
            constraint).

    Only shapes and finiteness are checked here; the signs and zeros are left to
    toppra's and Ruckig's own input validation, which report them as
    :class:`~planner.errors.TimingInfeasible` with the library's message.
    """

    joint_names: tuple[str, ...]
    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray

    def __post_init__(self) -> None:
        names = tuple(str(j) for j in self.joint_names)
        if not names or len(set(names)) != len(names):
            raise InvalidConfig(f"must be unique and non-empty, got {names}", field="joint_names")
        object.__setattr__(self, "joint_names", names)
        for key in ("velocity", "acceleration", "jerk"):
            object.__setattr__(self, key, _vector(f"limits.{key}", getattr(self, key), len(names)))

    @property
    def dof(self) -> int:
        """Number of joints n."""
        return len(self.joint_names)

    def to_dict(self) -> dict[str, list[float]]:
        """The plan JSON ``limits`` section: {velocity, acceleration, jerk} lists."""
        return {
            k: [float(v) for v in getattr(self, k)] for k in ("velocity", "acceleration", "jerk")
        }


@dataclass(frozen=True)
class StrokeInput:
    """One contact stroke as a joint path.

    Attributes:
        angles: joint angles along the stroke, unwrapped, shape (N, n) [rad], N >= 2.
        arc_length: the contact point's cumulative arc length along the surface,
            non-decreasing, shape (N,) [m].
        contact: True where the tool touches the surface, shape (N,). The cleaning-speed
            cap binds on the intervals between two contact waypoints.
    """

    angles: np.ndarray
    arc_length: np.ndarray
    contact: np.ndarray

    def __post_init__(self) -> None:
        q = np.array(self.angles, dtype=float)
        if q.ndim != 2 or q.shape[0] < 2:
            raise InvalidConfig(
                f"must have shape (N >= 2, n), got {q.shape}", field="stroke.angles"
            )
        if not np.all(np.isfinite(q)):
            raise InvalidConfig("contains NaN or Inf", field="stroke.angles")
        s = _vector("stroke.arc_length", self.arc_length, q.shape[0])
        c = np.array(self.contact, dtype=bool)
        if c.shape != (q.shape[0],):
            raise InvalidConfig(
                f"must have shape ({q.shape[0]},), got {c.shape}", field="stroke.contact"
            )
        ds = np.diff(s)
        if np.any(ds < 0.0):
            i = int(np.argmin(ds))
            raise InvalidConfig(
                f"must be non-decreasing; decreases by {-ds[i]:.3e} m after waypoint {i}",
                field="stroke.arc_length",
            )
        for arr in (q, c):
            arr.setflags(write=False)
        object.__setattr__(self, "angles", q)
        object.__setattr__(self, "arc_length", s)
        object.__setattr__(self, "contact", c)

    @classmethod
    def from_positions(
        cls, angles: np.ndarray, positions: np.ndarray, contact: np.ndarray
    ) -> StrokeInput:
        """Build from contact positions (N, 3) [m]: s is their cumulative chord length."""
        p = np.asarray(positions, dtype=float)
        if p.ndim != 2 or p.shape[1] != 3:
            raise InvalidConfig(f"must have shape (N, 3), got {p.shape}", field="stroke.positions")
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
        return cls(angles=angles, arc_length=s, contact=contact)

    @property
    def contact_length(self) -> float:
        """Arc length travelled between contact waypoints [m]."""
        both = self.contact[:-1] & self.contact[1:]
        return float(np.sum(np.diff(self.arc_length)[both]))


@dataclass(frozen=True)
class TransitionInput:
    """A transition between two rest states, through joint-space via points.

    The motion starts where the previous segment ends (the rest pose or a stroke's
    last waypoint) and ends where the next begins (a stroke's first waypoint or the
    rest pose); ``via`` holds the points in between, e.g. [lift above the end,
    lift above the next start]. End points repeated in ``via`` are harmless (legs
    shorter than ``TimingParams.duplicate_tol`` are dropped).

    Attributes:
        via: joint-space via points, unwrapped, shape (M, n) [rad], M >= 0.
    """

    via: np.ndarray

    def __post_init__(self) -> None:
        v = np.array(self.via, dtype=float)
        if v.size == 0:
            v = v.reshape(0, v.shape[-1] if v.ndim == 2 else 0)
        if v.ndim != 2:
            raise InvalidConfig(f"must have shape (M, n), got {v.shape}", field="transition.via")
        if not np.all(np.isfinite(v)):
            raise InvalidConfig("contains NaN or Inf", field="transition.via")
        v.setflags(write=False)
        object.__setattr__(self, "via", v)


#: Coarsest proof period [s] and largest proof tolerance [-]: the plan check resamples
#: every plan at 1 kHz (``CheckTolerances.resample_rate``) and allows the jerk 0.1 % over
#: its limit (``CheckTolerances.jerk_factor`` 1.001), so a coarser or looser proof would
#: hand over plans the check refuses (a scrubber proven at 20 Hz: jerk 1.005x).
MAX_CHECK_PERIOD = 1e-3
MAX_LIMIT_TOLERANCE = 1e-3

#: Ranges of the timing parameters that set how many samples a plan has [unit of the
#: field]: the output period dt as ``--rate`` (1 Hz to 10 kHz), the proof no finer than
#: 100 kHz and no coarser than the check's 1 kHz, the TOPP-RA grid no finer than 0.1 mm,
#: counts up to ~100x their defaults; the proof's tolerance within the check's; shares and
#: factors that stretch a piece's time (a ramp window of 1e9 x a / J, a shrink of 1e-9 per
#: re-timing asked for 1e9 proof samples, 7 GB) within 100x of their defaults or in (0, 1].
TIMING_RANGES = {
    "dt": (1e-4, 1.0),
    "check_period": (1e-5, MAX_CHECK_PERIOD),
    "limit_tolerance": (0.0, MAX_LIMIT_TOLERANCE),
    "retime_shrink": (0.5, 1.0),
    "ramp_factor": (0.01, 10.0),
    "geometric_jerk_share": (0.01, 1.0),
    "grid_step": (1e-4, 1.0),
    "grid_subdivisions": (2, 100),
    "max_retimes": (0, 1000),
    "local_resolves": (0, 100),
}


@dataclass(frozen=True)
class TimingParams:
    """Tunable parameters of the timing stage, each with its reason.

    Attributes:
        dt: sample period of the output trajectory [s]; the plan file's default 0.01 s
            (docs/formats.md). Planning sets it from the rate, dt = 1 / rate
            (``cleanplan plan --rate``, a batch job's ``rate``, ``PlanOptions.rate``):
            ``--set timing.dt`` is refused (exit 2), and ``PlanOptions`` refuses a
            ``timing.dt`` other than its default or 1 / rate.
        corner_angle: a stroke is cut (and comes to rest) where consecutive joint-space
            chords turn by more than this [rad]; 45 deg: sharper turns make the cubic
            spline through the waypoints overshoot and force near-zero speed anyway,
            and a cusp (180 deg) must stop.
        reversal_fraction: a turn over ``corner_angle`` is cut only where some joint
            reverses with both of its steps at least this fraction of the chords [-]. 0.7:
            a smoothed loop's joints slow into their turning points (on the sponge sample
            the elbow reverses with steps of 0.2-0.6 of the chord at the loops' 1 cm tips),
            so its 45-70 deg joint-space bends are followed at speed rather than stopped at,
            while a zigzag's tip or a cusp reverses a joint at 0.8 of the chord or more and
            is still cut; the 1 kHz proof holds the limits either way.
        cusp_angle: a turn over this is cut whatever the joints do [rad]; 120 deg.
        grid_subdivisions: TOPP-RA grid points per waypoint interval; 2 gives 2N - 1
            grid points for N waypoints, the "twice the waypoints" grid that keeps
            between-grid overshoot small (the dense proof catches the rest).
        grid_step: longest TOPP-RA grid interval in joint-space chord length [rad]; a
            waypoint interval longer than this gets more than ``grid_subdivisions``
            parts. 0.004 rad: the standard 5 mm tiling gives 0.013-0.02 rad between
            waypoints of the sponge's loops, where a 2-point grid overshoots the
            acceleration limits by up to 25 % between grid points; the 0.8 mm dense
            tiling (0.004-0.007 rad) keeps 2 parts.
        check_period: period of the dense resampling that proves the limits [s]; 1 kHz,
            the plan check's resampling (at most ``MAX_CHECK_PERIOD``, 1 ms). Where the
            output period ``dt`` is shorter (a rate above 1 kHz) the proof runs at ``dt``
            (:attr:`proof_period`): the check also measures the jerk between samples.
        limit_tolerance: allowed relative excess in the dense proof; 1e-3 (0.1 %) is
            below any controller's resolution and absorbs floating-point noise. At most
            ``MAX_LIMIT_TOLERANCE`` (1e-3): the check's ``jerk_factor`` allows no more.
        max_retimes: bounded number of re-timings with scaled limits when the dense
            proof fails; after that the stroke is TimingInfeasible.
        retime_shrink: at least this factor is applied to the scaled limits at each
            re-timing (0.995: the box filter's excess is a fraction of a percent, and a
            0.5 % step converges in a few iterations).
        arc_acceleration_bound: acceleration bound on the arc-length path dimension
            [m/s^2]; the surface has none, and 1e3 keeps toppra's LPs finite while never
            binding against joint-limited motion.
        duplicate_tol: consecutive waypoints closer than this (max-abs) are merged
            [rad]; 1e-9 is far below IK precision and avoids zero-length spline chords.
        height_tolerance: a transition sample with ``min_height`` below -this is a
            penetration [m]; 0.5 mm, the plan check's ``above_tolerance`` (its
            ``transfer_above`` row), so that the timing never hands over a lift the check
            refuses; the IK holds contact waypoints within the same 0.5 mm.
        interpolation_margin: the acceleration limits given to TOPP-RA and Ruckig are
            lowered by this many ``jerk * dt`` [-]. The check (and a controller)
            rebuilds the motion between samples by quintic Hermite interpolation of
            p, v, a, which overshoots an acceleration plateau by up to 0.0237 of a jerk
            step times dt; jerk steps reach 2 J, so 0.05 keeps the rebuilt motion within
            the nominal limit (0.5 % of a PR2 shoulder's 1.5 rad/s^2).
        geometric_jerk_share: the share of each joint's jerk limit left to the path's own
            third-derivative term ``q3(u) sd^3`` [-]: where the waypoints turn sharply the
            path speed is capped so that this term stays below it; 0.5 leaves the other
            half to the acceleration ramps.
        ramp_factor: the box-filter window of every stroke piece starts at this multiple
            of ``max_j(acceleration_j / jerk_j)`` [-]; 1 is the time a jerk-limited joint
            needs to build up full acceleration (the filtered trapezoid is the classical
            double-S profile at the jerk limit). The dense proof widens it where the
            jerk still exceeds the limit.
        stroke_jerk: hold the jerk limits on strokes too [-]. True by default: the
            path-speed cap of ``geometric_jerk_share``, the box filter over
            ``ramp_factor * max(a / J)`` and the 1 kHz proof of ``|jerk| <= J`` (the plan
            report says so: ``report.timings.jerk_limited``); TOPP-RA has no jerk
            constraint, so a piece whose curvature terms exceed J is slowed around the
            offending samples first (planner.timing.warp), then as a whole (on the
            standard surface: sponge 1.395x, sweeper 1.031x, scrubber 1.292x the
            non-jerk optimum plus lifts). False is the former time-optimal timing under
            velocity and acceleration limits only (sponge 1.03x), with continuous
            acceleration but a bang-bang jerk of up to ~9.4x the limit, reported as
            ``report.timings.proof.stroke_jerk_ratio``; Ruckig's transitions are
            jerk-limited either way.
        ramp_window: the box-filter window of every stroke piece when ``stroke_jerk`` is
            False [s]. 0.02 s, two output periods: the acceleration changes over at least
            two samples instead of jumping, and the averaging moves the motion little off
            TOPP-RA's (a wider window averages the path speed across tight curves, where
            the joint accelerations then overshoot and the proof slows the piece: 0.1 s
            costs 14 % on the sponge sample, 0.02 s 4 %).
        local_resolves: where the proof finds the acceleration over its limit, the piece
            is solved again by TOPP-RA with its path speed capped around those samples,
            at most this many times, before the uniform slow-downs [-]. 1: one local fix
            costs one more solve and removes most of the excess (sponge sample: 1.03x
            instead of 1.05x the optimum); a slow-down would slow the whole piece.
        resolve_ratio: the local re-solve is tried only when the acceleration ratio
            exceeds this [-]; below it the uniform slow-down costs at most
            ``1 - 1 / sqrt(1.06)`` = 2.9 % of the piece, about what a re-solve and its
            second proof cost in planning time on the dense sample (0.1 s per stroke).
    """

    dt: float = 0.01
    corner_angle: float = math.radians(45.0)
    reversal_fraction: float = 0.7
    cusp_angle: float = math.radians(120.0)
    grid_subdivisions: int = 2
    grid_step: float = 0.004
    check_period: float = 1e-3
    limit_tolerance: float = 1e-3
    max_retimes: int = 8
    retime_shrink: float = 0.995
    arc_acceleration_bound: float = 1e3
    duplicate_tol: float = 1e-9
    height_tolerance: float = 5e-4
    ramp_factor: float = 1.0
    interpolation_margin: float = 0.05
    geometric_jerk_share: float = 0.5
    stroke_jerk: bool = True
    ramp_window: float = 0.02
    local_resolves: int = 1
    resolve_ratio: float = 1.06

    @property
    def proof_period(self) -> float:
        """Period of the dense proof [s]: ``check_period``, or ``dt`` where that is shorter."""
        return min(self.check_period, self.dt)

    def __post_init__(self) -> None:
        positive = (
            "dt",
            "corner_angle",
            "check_period",
            "limit_tolerance",
            "retime_shrink",
            "arc_acceleration_bound",
            "duplicate_tol",
            "height_tolerance",
            "ramp_factor",
            "interpolation_margin",
            "geometric_jerk_share",
            "ramp_window",
            "grid_step",
        )
        require_positive(self, positive, field_prefix="timing.")
        if not self.retime_shrink < 1.0:
            raise InvalidConfig("must be < 1", field="timing.retime_shrink")
        if int(self.grid_subdivisions) < 2:
            raise InvalidConfig("must be >= 2", field="timing.grid_subdivisions")
        if not (math.isfinite(float(self.resolve_ratio)) and self.resolve_ratio >= 1.0):
            raise InvalidConfig(
                f"must be finite and >= 1, got {self.resolve_ratio}", field="timing.resolve_ratio"
            )
        if int(self.local_resolves) < 0:
            raise InvalidConfig("must be >= 0", field="timing.local_resolves")
        if int(self.max_retimes) < 0:
            raise InvalidConfig("must be >= 0", field="timing.max_retimes")
        if not isinstance(self.stroke_jerk, bool):
            raise InvalidConfig(
                f"must be true or false, got {self.stroke_jerk!r}", field="timing.stroke_jerk"
            )
        require_in_ranges(self, TIMING_RANGES, field_prefix="timing.")  # work and memory


def planning_limits(limits: Limits, params: TimingParams) -> tuple[np.ndarray, np.ndarray]:
    """Velocity (n,) [rad/s] and acceleration (n,) [rad/s^2] limits handed to TOPP-RA and Ruckig.

    ``v / (1 + limit_tolerance)`` and ``(a - interpolation_margin * J * dt) /
    (1 + limit_tolerance)``: the dense proof allows ``limit_tolerance`` above these,
    which is then still within the nominal limits at every sample, and the margin
    covers the overshoot of a quintic reconstruction between samples. A non-positive
    result is left to toppra's and Ruckig's validation (TimingInfeasible).
    """
    k = 1.0 + params.limit_tolerance
    acc = limits.acceleration - params.interpolation_margin * limits.jerk * params.dt
    return limits.velocity / k, acc / k
