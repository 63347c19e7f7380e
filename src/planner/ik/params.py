"""Parameters of the IK-and-QP layer: every tolerance and threshold, with its reason."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from extraction.plain import plain

from ..errors import InvalidConfig
from ..validation import require_in_ranges, require_positive

#: Seed methods of the first waypoint (``IKParams.seed_method``).
SEED_METHODS = ("newton", "nlp")


#: Ranges of the IK parameters that set how much work a plan is [unit of the field]:
#: iteration and start counts up to 100x their defaults, substeps no finer than 0.1 mm,
#: 1 mrad and 0.1 ms (each waypoint would otherwise need millions of QPs), collision rows
#: up to 1000 (more than the PR2's SRDF has pairs; 1e9 allocated 7 GB). The task
#: tolerances no finer than 10 um and 0.1 mrad: the QP's rows are scaled by them, and at
#: 1e-9 its step matrix is singular in floating point; no coarser than 10 cm and pi.
IK_RANGES = {
    "contact_tolerance": (1e-5, 0.1),
    "path_tolerance": (1e-5, 0.1),
    "lift_tolerance": (1e-5, 0.1),
    "tilt_tolerance": (1e-4, math.pi),
    "yaw_tolerance": (1e-4, math.pi),
    "lift_tilt_tolerance": (1e-4, math.pi),
    "max_iterations": (1, 1000),
    "stroke_start_iterations": (1, 10_000),
    "qp_max_iter": (1, 100_000),
    "seed_iterations": (1, 10_000),
    "max_branches": (1, 100),
    "collision_rows": (1, 1000),
    "max_reseeds": (0, 20),
    "lift_retries": (0, 10),
    "seed_starts": (0, 10_000),
    "nlp_seed_starts": (0, 1000),
    "max_substep": (1e-4, 1.0),
    "max_substep_angle": (1e-3, 3.2),
    "min_step_duration": (1e-4, 10.0),
}


@dataclass(frozen=True)
class IKParams:
    """Tolerances and solver settings of :func:`planner.ik.solve_ik`.

    Task tolerances (checked on the achieved pose after every accepted step):
        contact_tolerance: distance of the contact point from the surface plane while in
            contact [m]. 0.4 mm: well inside a sponge's or a squeegee's compliance, and
            0.1 mm inside the plan check's 0.5 mm (``check.contact_distance``), the margin
            the timed spline between two waypoints may bulge by (waypoints tracked at
            0.49 mm gave contact samples past 0.5 mm).
        path_tolerance: in-plane distance of the contact point from its waypoint [m].
            1 mm: a fraction of the 5 mm waypoint spacing, invisible in coverage.
        tilt_tolerance: angle between the contact-frame z axis and the surface normal [rad].
            1 deg: keeps a flat tool's edge within ~1.5 mm of the surface over 9 cm.
        yaw_tolerance: angle between the contact-frame x axis and the working direction,
            uni-directional tools only [rad]. 2 deg: a squeegee blade stays square.
        lift_tolerance: position error on lifts and transfers [m]. 5 mm: lifts only need to
            clear the surface, they are not cleaning.
        lift_tilt_tolerance: tilt error on lifts and transfers [rad]. 5 deg, same reason.
        lift_retries: how often a lift waypoint out of reach is tried again with its
            height above the surface halved (:mod:`.lifts`) [-]; 0 never lowers one.
            2: a 5 cm lift goes to 2.5 and 1.25 cm.
        min_lift_height: a lift is never lowered below this height above the surface [m].
            1 cm: the transitions' clearance floor, twice the lift tolerance.

    Limits:
        position_margin: margin inside the position limits [rad]; ``None`` takes the
            robot's (``RobotModel.position_margin``).
        reference_speed: contact-point speed the per-step joint velocity bound assumes
            [m/s]. 0.25 m/s is the fastest cleaning speed in tools.yaml but one, so a path
            that passes is timeable near cleaning speeds without a joint-velocity limit. An
            arm too slow for it is refused at "its velocity bound", with the lower speed to
            set; the timing, not this, sets the plan's speed.
        min_step_duration: floor of the step duration used for the velocity bound [s].
            20 ms lets the arm reconfigure a little at stationary waypoints.

    Sparse waypoints (e.g. a transfer between strokes is one jump):
        max_substep: waypoints farther apart than this are reached through intermediate
            goals on the straight line [m]. 1 cm: two waypoint spacings, where one warm
            QP step still converges.
        max_substep_angle: same for the rotation between waypoints [rad]. 0.1 rad.

    QP and iterations:
        band_fraction: the QP's task bands are this fraction of each tolerance, so the
            first-order step leaves room for linearisation error. 0.5: halves the error.
        damping: Levenberg damping of the step, weight per rad^2 of ||dq||^2. Small next to
            the task terms (which are normalised by their tolerances).
        posture_weight: weight per rad^2 pulling the limited joints to mid-range (uses the
            redundancy, keeps joint-limit margin).
        max_iterations: QP iterations per waypoint before it is declared unreachable. A warm
            step usually needs 1.
        stroke_start_iterations: iterations allowed where a run (stroke or lift) begins and
            at each intermediate goal, where the step can be larger.
        qp_max_iter: OSQP iteration cap per solve.
        qp_eps: OSQP absolute/relative tolerance (rows are normalised: 1 = one tolerance).
        qp_residual_tolerance: our own check of l <= A x <= u, in normalised units for task
            rows and radians for box rows. 1e-3: 0.1% of a tolerance.

    Collision avoidance (:mod:`.constraints.collision_avoidance`, :mod:`.collision_scene`):
        avoid_collisions: keep every arm link clear of the table under the surface and of
            the robot's other links (the SRDF pairs); off, the path is tracked as if the
            arm were alone (the plan check still measures it).
        collision_margin: the distance every arm link's convex hull keeps from the table
            top (the surface plane) [m]. 2 cm: room for the motion between samples and for
            a link's hull above its mesh, which the plan check measures against -0.5 mm
            (``CheckTolerances.table_penetration``).
        self_collision_margin: the distance two links' convex hulls keep (the SRDF pairs
            and every moving link vs the held body) [m]. 2 mm: the body's hulls already
            over-approximate it by centimetres (the PR2's upper arm is 14 cm from the torso
            mesh where their hulls touch), and the plan check measures the same hulls
            against -0.5 mm (``CheckTolerances.self_penetration``); 2 cm there keeps the PR2 from its ordinary work poses, and 5 mm
            from the base poses its multi-base plans choose.
        collision_tolerance: how far inside the margin a tracked waypoint may end (the
            step is first-order: a curved hull can overshoot its row slightly), and the
            unit of the QP rows [m]. 1 mm: a twentieth of the margin.
        collision_activation: pairs whose distance is within this of their margin
            get a row (the broad phase measures no pair provably farther) [m]. 5 cm: farther than a step moves a
            link at the reference speed, so no pair enters the margin unseen.
        collision_gain: velocity-damper gain: per step a pair may close at most this
            fraction of its slack to the margin (0, 1] [-]. 0.5: mink's and pink's
            gains are of this order; 1 lets a pair reach the margin in one step.
        collision_step_limit: trust region of a step while a pair is inside its margin
            and is pushed out [rad]. 0.05 rad: a link 0.5 m out moves
            2.5 cm, over which a hull's distance is close to its first order.
        collision_rows: rows of the collision constraint (the pairs of least slack) [-].
            8: the arm rarely has more than a few pairs near the margin at once.

    Seed (constrained multi-start IK of the first waypoint):
        seed_starts: random starts besides the rest and mid-range configurations.
        seed_iterations: Newton iterations per start.
        step_limit: trust region of one Newton or QP step, seed and tracking [rad]. 0.4 rad
            keeps the linearisation meaningful.
        seed_rng_seed: seed of ``numpy.random.default_rng`` for the starts (determinism).
        branch_distance: two seed solutions closer than this (max joint difference) are
            the same branch [rad].
        manipulability_weight: weight of normalised manipulability against the normalised
            joint-limit margin in the branch score.
        max_branches: branches tried, best score first, before the path is declared
            unreachable.
        max_reseeds: when no branch of the first waypoint tracks the path, how many other
            waypoints are seeded (the first contact waypoint, then where the tracking got
            stuck), the waypoints before each reached backwards from it [-]. Each costs up
            to ``max_branches`` more tracking passes, on failing paths only. 1: the first
            contact waypoint; seeding where the tracking got stuck as well (2) turned none
            of the randomized suite's failures into a plan (those waypoints lie outside the
            screened cell centres and no start reaches them).
        seed_method: "newton" (projected damped Newton multi-start, :mod:`.seed`) or
            "nlp" (margin-and-manipulability NLP solved by IPOPT, :mod:`.seed_nlp`).
        nlp_seed_starts: random starts of the "nlp" seed besides rest and mid-range;
            fewer than ``seed_starts``: one IPOPT solve (~15 ms measured) costs about five
            Newton runs (~3 ms), and most starts converge to the same optimum.
        seed_clearance: when every branch of the seed (either method) holds a pair of
            the collision scene inside its margin, search again with the collision rows
            in every step, from those branches, then from the starts (:mod:`.seed_clear`),
            and try its clear branches first. Costs nothing where a branch is clear;
            0.14-1.3 s CPU where none is (19 PR2 points behind the shoulder). Off: the
            colliding branches are tried as they are (the tracking's rows may push a
            pair out on the way).
    """

    contact_tolerance: float = 0.4e-3
    path_tolerance: float = 1.0e-3
    tilt_tolerance: float = math.radians(1.0)
    yaw_tolerance: float = math.radians(2.0)
    lift_tolerance: float = 5.0e-3
    lift_tilt_tolerance: float = math.radians(5.0)
    lift_retries: int = 2
    min_lift_height: float = 0.01
    position_margin: float | None = None
    reference_speed: float = 0.25
    min_step_duration: float = 0.02
    max_substep: float = 0.01
    max_substep_angle: float = 0.1
    band_fraction: float = 0.5
    damping: float = 1e-3
    posture_weight: float = 1e-4
    max_iterations: int = 4
    stroke_start_iterations: int = 40
    qp_max_iter: int = 400
    qp_eps: float = 1e-5
    qp_residual_tolerance: float = 1e-3
    avoid_collisions: bool = True
    collision_margin: float = 0.02
    self_collision_margin: float = 0.002
    collision_tolerance: float = 1.0e-3
    collision_activation: float = 0.05
    collision_gain: float = 0.5
    collision_step_limit: float = 0.05
    collision_rows: int = 8
    seed_starts: int = 24
    seed_iterations: int = 60
    step_limit: float = 0.4
    seed_rng_seed: int = 0
    branch_distance: float = 0.1
    manipulability_weight: float = 0.5
    max_branches: int = 3
    max_reseeds: int = 1
    seed_method: str = "newton"
    nlp_seed_starts: int = 4
    seed_clearance: bool = True

    def __post_init__(self) -> None:
        require_positive(
            self,
            (
                "contact_tolerance",
                "path_tolerance",
                "tilt_tolerance",
                "yaw_tolerance",
                "lift_tolerance",
                "lift_tilt_tolerance",
                "min_lift_height",
                "reference_speed",
                "min_step_duration",
                "max_substep",
                "max_substep_angle",
                "qp_eps",
                "qp_residual_tolerance",
                "step_limit",
                "branch_distance",
                "collision_tolerance",
                "collision_activation",
                "collision_step_limit",
            ),
        )
        for name in ("collision_margin", "self_collision_margin"):
            v = getattr(self, name)
            if not v >= 0.0 or not np.isfinite(v):
                raise InvalidConfig("must be a finite length >= 0 [m]", field=name)
        if not 0.0 < self.collision_gain <= 1.0:
            raise InvalidConfig(
                f"must be in (0, 1], got {self.collision_gain}", field="collision_gain"
            )
        if not 0.0 < self.band_fraction <= 1.0:
            raise InvalidConfig(
                f"must be in (0, 1], got {self.band_fraction}", field="band_fraction"
            )
        for name in ("damping", "posture_weight", "manipulability_weight"):
            if not getattr(self, name) >= 0.0:
                raise InvalidConfig("must be >= 0", field=name)
        for name in (
            "max_iterations",
            "stroke_start_iterations",
            "qp_max_iter",
            "seed_iterations",
            "max_branches",
            "collision_rows",
        ):
            if int(getattr(self, name)) < 1:
                raise InvalidConfig("must be >= 1", field=name)
        for name in ("seed_starts", "nlp_seed_starts"):
            if getattr(self, name) < 0:
                raise InvalidConfig("must be >= 0", field=name)
        seed = self.seed_rng_seed
        if (
            isinstance(seed, bool)
            or not isinstance(seed, int | np.integer)
            or not 0 <= seed < 2**63
        ):
            raise InvalidConfig(
                f"must be an integer in [0, 2**63), got {plain(seed)}", field="seed_rng_seed"
            )
        if self.seed_method not in SEED_METHODS:
            raise InvalidConfig(
                f"must be one of {SEED_METHODS}, got {self.seed_method!r}", field="seed_method"
            )
        if self.position_margin is not None and not self.position_margin >= 0.0:
            raise InvalidConfig("must be >= 0 [rad]", field="position_margin")
        require_in_ranges(self, IK_RANGES)  # bounded work: no --set may make it absurd
