"""Multi-base plans: one surface cleaned from several base poses, one trajectory per pose.

:func:`plan_multi` tiles the whole surface once (:func:`planner.tiling.synthesize` with
the tool's :func:`~planner.pipeline.tiling_footprint`), chooses the base poses
(``bases="auto"``: :func:`~planner.reach.bases.plan_bases`; or the given [x, y, yaw]
list), computes each pose's reach map on the surface (``resolution``, full IK and
collision: the verification of the chosen set), splits the tiled path into one patch per
pose (:mod:`.patches`) and plans each patch with :func:`planner.pipeline.plan_path` with
the robot at that pose (``PlanOptions.base_pose``: the world is where the surface and
the path are; the robot model is placed in it).

The file (``cleanplan.multi_plan/1``, read by ``cleanplan check``)::

    {"format": "cleanplan.multi_plan/1",
     "report": {"bases", "coverage", "unreached_points", ...},
     "segments": [{"base_pose": [x, y, yaw], "trajectory": <cleanplan.joint_trajectory/1>}]}

``coverage`` is the union over the segments of their executed contact samples (FK of
each segment's trajectory with its own base pose), rasterized like
:func:`planner.pipeline.executed_coverage`; ``unreached_points`` are the surface-frame
(x, y) of tiled contact waypoints no base reaches (left out of every patch).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from extraction import CleaningPattern, Surface
from extraction.io_atomic import write_text_atomic
from extraction.plain import plain
from extraction.surface import yaw_refusal

from ..coverage import CoverageParams, coverage
from ..errors import CollisionUnavoidable, Infeasible, InvalidConfig, UnreachableWaypoint
from ..pipeline import (
    Plan,
    PlanOptions,
    choose_tool,
    contact_poses,
    contact_runs,
    plan_path,
    tiling_footprint,
)
from ..robot import load_robot
from ..robot.default_contact import require_no_default_contact
from ..tiling import synthesize
from ..tools import Tool
from ..trajectory import FLOAT_DECIMALS, plan_to_json
from .bases import BaseParams, BasePlan, plan_bases, surface_in_base
from .footprint import require_base_clear_of_table
from .grid import ReachContext, ReachMap, ReachParams, reach_map
from .patches import Patches, PatchParams, split_path

MULTI_FORMAT = "cleanplan.multi_plan/1"


@dataclass(frozen=True)
class MultiParams:
    """Settings of a multi-base plan.

    Attributes:
        resolution: grid spacing of the per-pose verification maps the split uses [m].
            2 cm: the single-map default, a quarter of the smallest tool footprint.
        reach: the verification maps' settings (resolution replaced by ``resolution``).
        bases: the base planner's settings (``bases="auto"``).
        patches: the split's settings (overlap of split strokes, lift height).
        coverage: raster of the union coverage.
        max_repairs: largest number of re-splits after a patch's plan failed: its
            tracking IK missed a waypoint its map reached, or the plan was infeasible
            otherwise (see :func:`_plan_patches` and :func:`_repaired`).
        repair_radius: after such a miss, the base keeps only the cells nearer to it than
            the miss less this many cells [-]. 1: misses come in bands along the outer
            edge of reach; one 2 cm cell back keeps what the IK still reaches. After a
            collision at a waypoint, the cells within this many cells + 1 of it go.
        verify: check every segment's plan with :func:`planner.check.check_plan` and
            treat a failure at a sample (contact off the plane at the edge of reach) as
            a miss there.
    """

    resolution: float = 0.02
    reach: ReachParams = field(default_factory=ReachParams)
    bases: BaseParams = field(default_factory=BaseParams)
    patches: PatchParams = field(default_factory=PatchParams)
    coverage: CoverageParams = field(default_factory=CoverageParams)
    max_repairs: int = 30
    verify: bool = True
    repair_radius: int = 1


@dataclass(frozen=True)
class Segment:
    """One base pose and the plan of its patch.

    Attributes:
        base_pose: [x, y, yaw] in the world, shape (3,) (m, m, rad).
        plan: the planned patch (its robot is placed at ``base_pose``).
        base_index: index of the pose among the chosen ones.
    """

    base_pose: np.ndarray
    plan: Plan
    base_index: int


@dataclass(frozen=True)
class MultiPlan:
    """A surface planned from several base poses.

    Attributes:
        segments: the planned patches, in base order (bases with an empty patch omitted).
        poses: every chosen base pose, shape (B, 3) (m, m, rad).
        surface: the surface; tool: the tool.
        path: the tiled path of the whole surface.
        patches: how the path was split.
        maps: per chosen pose, its verification reach map on the surface.
        coverage: union coverage of the executed contact samples [-].
        unreached_points: surface-frame (x, y) of contact waypoints no base reaches,
            shape (U, 2) [m].
        base_plan: the base planner's result (``bases="auto"``), else ``None``.
        repairs: (base index, x, y [m]) of each waypoint whose tracking IK failed and
            whose cells were taken out of that base's mask.
        seconds: wall-clock time per stage [s] (not written to files).
    """

    segments: tuple[Segment, ...]
    poses: np.ndarray
    surface: Surface
    tool: Tool
    path: Any
    patches: Patches
    maps: tuple[ReachMap, ...]
    coverage: float
    unreached_points: np.ndarray
    base_plan: BasePlan | None
    repairs: tuple[tuple[int, float, float], ...]
    seconds: dict[str, float]

    def report(self) -> dict[str, Any]:
        """The ``report`` section (rounded; no wall-clock times)."""
        out: dict[str, Any] = {
            "coverage": round(self.coverage, 6),
            "bases": len(self.poses),
            "segments": len(self.segments),
            "footprint": [float(v) for v in self.segments[0].plan.robot.footprint]
            if self.segments
            else None,
            "split_strokes": len(self.patches.split_strokes),
            "repairs": len(self.repairs),
            "unreached_points": [[float(x), float(y)] for x, y in self.unreached_points],
            "segment_coverage": [round(float(s.plan.coverage), 6) for s in self.segments],
        }
        if self.base_plan is not None:
            out["lower_bound"] = self.base_plan.lower_bound
        return _rounded(out)

    def to_dict(self) -> dict[str, Any]:
        """The ``cleanplan.multi_plan/1`` mapping (floats rounded as in plan files)."""
        return {
            "format": MULTI_FORMAT,
            "report": self.report(),
            "segments": [
                {
                    "base_pose": _rounded([float(v) for v in s.plan.robot.base_pose]),
                    "trajectory": s.plan.to_plan_dict(),
                }
                for s in self.segments
            ],
        }

    def summary(self) -> dict[str, Any]:
        """Short JSON-able summary for the terminal (includes wall-clock times)."""
        return {
            "bases": len(self.poses),
            "segments": len(self.segments),
            "coverage": round(self.coverage, 4),
            "unreached_points": len(self.unreached_points),
            "duration": round(sum(s.plan.trajectory.duration for s in self.segments), 3),
            "seconds": {k: round(v, 3) for k, v in self.seconds.items()},
        }


def _rounded(obj: Any) -> Any:
    """Floats rounded to the plan files' ``FLOAT_DECIMALS`` (-0.0 to 0.0), recursively."""
    if isinstance(obj, dict):
        return {str(k): _rounded(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_rounded(v) for v in obj]
    if isinstance(obj, float):
        if not math.isfinite(obj):
            raise InvalidConfig(f"non-finite number {obj} cannot be written to a plan")
        return round(obj, FLOAT_DECIMALS) + 0.0
    return obj


def multi_to_json(multi: MultiPlan) -> str:
    """Byte-stable JSON text: sorted keys, each trajectory laid out by ``plan_to_json``."""
    import json

    data = multi.to_dict()
    parts = []
    for seg in data["segments"]:
        inner = plan_to_json(seg["trajectory"]).rstrip("\n")
        parts.append(
            "{" + f'"base_pose": {json.dumps(seg["base_pose"])}, "trajectory": ' + inner + "}"
        )
    head = (
        "{"
        + f'"format": {json.dumps(data["format"])}, '
        + f'"report": {json.dumps(data["report"], sort_keys=True, allow_nan=False)}, '
    )
    return head + '"segments": [\n' + ",\n".join(parts) + "\n]}\n"


def write_multi_plan(multi: MultiPlan, path: str | Path) -> None:
    """Write the multi-plan JSON atomically (see :func:`multi_to_json`)."""
    write_text_atomic(Path(path), multi_to_json(multi))


#: Two given base poses closer than this ([m], [rad]) are one pose listed twice: 1 mm and
#: 1 mrad, well under a base's localisation error (7 nrad apart, pi and -pi rounded, were
#: planned as two bases, the second getting nothing).
DUPLICATE_POSE = (1e-3, 1e-3)


def _poses(bases: Any, surface: Surface, footprint: np.ndarray) -> np.ndarray:
    """The given base poses as shape (B, 3), validated (finite, clear of the table)."""
    try:
        poses = np.array([[float(v) for v in b] for b in bases], dtype=float)
    except (TypeError, ValueError):
        raise InvalidConfig(
            f"expected [[x, y, yaw], ...], got {plain(bases)}", field="bases"
        ) from None
    if poses.ndim != 2 or poses.shape[1] != 3 or len(poses) == 0:
        raise InvalidConfig(f"expected [[x, y, yaw], ...], got {plain(bases)}", field="bases")
    if not np.all(np.isfinite(poses)):
        raise InvalidConfig("base poses must be finite", field="bases")
    for k, pose in enumerate(poses):
        refusal = yaw_refusal(float(pose[2]))
        if refusal:
            raise InvalidConfig(f"yaw {refusal}", field=f"bases[{k}]")
        require_base_clear_of_table(pose, footprint, surface, field=f"bases[{k}]")
        for j in range(k):
            turn = math.remainder(float(pose[2] - poses[j][2]), 2.0 * math.pi)
            near = np.allclose(pose[:2], poses[j][:2], rtol=0.0, atol=DUPLICATE_POSE[0])
            if near and abs(turn) < DUPLICATE_POSE[1]:
                raise InvalidConfig(
                    f"is bases[{j}] again, {plain(pose.tolist())}: give each base pose once",
                    field=f"bases[{k}]",
                )
    return poses


def verification_maps(
    poses: np.ndarray,
    surface: Surface,
    tool: Tool,
    options: PlanOptions,
    params: ReachParams,
) -> tuple[ReachMap, ...]:
    """Each pose's reach map of ``surface`` (the surface moved into the base frame, so one
    robot model and one :class:`ReachContext` serve every pose)."""
    rob = load_robot(options.robot, torso=options.torso, base_pose=[0.0, 0.0, 0.0])
    ctx = None
    out = []
    for pose in poses:
        moved = surface_in_base(surface, pose)
        ctx = ctx or ReachContext(rob, tool, params, moved)
        out.append(reach_map(rob, tool, moved, params, ctx))
    return tuple(out)


def plan_multi(
    pattern: CleaningPattern,
    surface: Surface,
    options: PlanOptions | None = None,
    bases: str | Sequence[Sequence[float]] = "auto",
    progress: Callable[[str], None] | None = None,
    params: MultiParams = MultiParams(),
) -> MultiPlan:
    """Plan ``pattern`` on ``surface`` from several base poses (see the module doc).

    Args:
        pattern: the cleaning pattern; surface: the target surface (world frame).
        options: plan options; their ``base_pose`` is replaced per segment.
        bases: ``"auto"`` or base poses [[x, y, yaw], ...] (m, m, rad).
        progress: called with one-line messages.
        params: maps, base planner, split and coverage settings.

    Raises:
        InvalidConfig: bad bases (not finite, overlapping the table), tool or options.
        UnreachableWaypoint, TimingInfeasible: a patch cannot be planned.
    """
    options = PlanOptions() if options is None else options
    say = progress or (lambda _msg: None)
    seconds: dict[str, float] = {}
    tool = choose_tool(pattern, options.tool)

    t0 = time.perf_counter()
    width, depth = tiling_footprint(tool)
    path = synthesize(pattern, surface, options.tiling, tool_width=width, tool_depth=depth)
    seconds["tiling"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    base_plan = None
    # before the base planning: links the SRDF leaves in collision at rest fail every plan
    require_no_default_contact(
        load_robot(options.robot, torso=options.torso, base_pose=[0.0, 0.0, 0.0])
    )
    if isinstance(bases, str):
        if bases != "auto":
            raise InvalidConfig(
                f"expected 'auto' or a list of poses, got {plain(bases)}", field="bases"
            )
        held = dataclasses.replace(params.bases.reach, ik=options.ik)  # the IK's margins
        base_plan = plan_bases(
            surface,
            tool,
            robot=options.robot,
            torso=options.torso,
            params=dataclasses.replace(params.bases, reach=held),
        )
        poses = base_plan.poses
        if len(poses) == 0:
            raise InvalidConfig("no base pose reaches any point of the surface", field="bases")
    else:
        rob = load_robot(options.robot, torso=options.torso, base_pose=[0.0, 0.0, 0.0])
        poses = _poses(bases, surface, rob.footprint)
    seconds["bases"] = time.perf_counter() - t0
    say(f"bases: {len(poses)} in {seconds['bases']:.2f} s")

    t0 = time.perf_counter()
    # the maps hold the collision margins of the IK that plans the patches
    rp = dataclasses.replace(params.reach, resolution=params.resolution, ik=options.ik)
    maps = verification_maps(poses, surface, tool, options, rp)
    m0 = maps[0]
    reach = np.array([m.reachable for m in maps])
    margin = np.array([m.margin for m in maps])
    seconds["maps"] = time.perf_counter() - t0
    say(f"maps: {len(maps)} in {seconds['maps']:.2f} s")

    t0 = time.perf_counter()
    patches, segments, repairs = _plan_patches(
        path, surface, tool, options, pattern.tool_class, poses, reach, margin, m0, params, say
    )
    seconds["plan"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    cov = union_coverage([s.plan for s in segments], surface, tool, params.coverage)
    seconds["coverage"] = time.perf_counter() - t0
    local = surface.to_surface(np.asarray(path.position)[patches.unreached])
    return MultiPlan(
        segments=tuple(segments),
        poses=np.asarray(poses, dtype=float).reshape(-1, 3),
        surface=surface,
        tool=tool,
        path=path,
        patches=patches,
        maps=maps,
        coverage=cov,
        unreached_points=local[:, :2].reshape(-1, 2),
        base_plan=base_plan,
        repairs=tuple(repairs),
        seconds=seconds,
    )


def _plan_patches(
    path, surface, tool, options, tool_class, poses, reach, margin, grid, params, say
):
    """Split and plan until every patch plans (see :data:`MultiParams.max_repairs`).

    A patch whose plan fails (a waypoint the tracking IK cannot reach from its base: the
    map's point IK reached its cell, but the path-following IK does not get there; a
    collision; any other infeasible plan) takes cells out of that base's mask
    (:func:`_repaired`); the path is split again and the patches that changed are
    planned again (unchanged ones are kept).
    """
    reach = reach.copy()
    done: dict[tuple, Plan] = {}
    repairs: list[tuple[int, float, float]] = []
    failure = None
    for _ in range(params.max_repairs + 1):
        patches = split_path(path, surface, reach, grid.shape, grid.cell, margin, params.patches)
        if all(patch is None for patch in patches.paths):
            # the repairs took every base's reach away: the last miss says why, rather
            # than an empty plan (exit 0, zero segments) that the check refuses
            if failure is not None:
                raise failure[1]
            raise Infeasible("no base pose's reach holds any part of the path")
        segments: list[Segment] = []
        failure = None
        for b, patch in enumerate(patches.paths):
            if patch is None:
                continue
            key = (b, patches.pieces[b])
            if key not in done:
                pose = tuple(float(v) for v in poses[b])
                opts = dataclasses.replace(options, base_pose=pose)
                try:
                    plan = plan_path(patch, surface, tool, opts, tool_class=tool_class)
                    if params.verify:
                        _verify(plan)
                    done[key] = plan
                except Infeasible as exc:
                    failure = (b, exc, patch)
                    break
                say(f"segment {b}: {len(patch)} waypoints, coverage {done[key].coverage:.3f}")
            segments.append(Segment(np.array(poses[b]), done[key], b))
        if failure is None:
            return patches, segments, repairs
        b, exc, patch = failure
        keep, where = _repaired(exc, patch, b, poses[b], surface, grid, params, repairs)
        reach[b] &= keep
        repairs.append((b, *where))
        at = "misses" if isinstance(exc, UnreachableWaypoint) else "fails"
        say(f"repair: base {b} {at} ({where[0]:.3f}, {where[1]:.3f}) m: {exc}")
    raise failure[1]


#: Earlier repairs of a base nearer than this to a new collision's waypoint widen its
#: repair [m] (:func:`_repaired`): the same failure again, not another place.
REPAIR_NEIGHBOURHOOD = 0.1


def _repaired(exc, patch, b, pose, surface, grid, params, repairs=()) -> tuple[np.ndarray, tuple]:
    """(the cells base ``b`` keeps, shape (N,), and the surface-frame (x, y) [m] of the
    failure) after its patch's plan failed with ``exc``:

    - an unreachable waypoint (the tracking IK fails at the outer edge of a base's
      reach): the cells at least as far from the base as the miss, less
      ``repair_radius`` cells, are dropped;
    - a collision at a waypoint (the arm folded against its body near the base, or a
      link at the table): the cells within ``repair_radius`` + 1 cells of it, twice as
      far for each earlier repair of the same base within :data:`REPAIR_NEIGHBOURHOOD`
      of it (``repairs``: (base, x, y)); a lift between two pieces moves with the cut and
      met the same pair again, 30 times on a review's wall);
    - the base's rest pose in collision (in a wall): every cell of the base;
    - any other failure (a transition that collides or cannot be timed, a contact the
      timed path cannot hold): every cell of the patch, since nothing names the place.
    """
    cell = max(grid.cell)
    if isinstance(exc, CollisionUnavoidable) and exc.where == "the rest pose":
        # every plan from this base starts there: none of its patches can plan
        local = surface.to_surface(np.array([[pose[0], pose[1], 0.0]]))[0]
        return np.zeros(len(grid.points), dtype=bool), (float(local[0]), float(local[1]))
    if isinstance(exc, UnreachableWaypoint):
        local = surface.to_surface(np.asarray(exc.position, dtype=float)[None])[0]
        base_s = surface.to_surface(np.array([[pose[0], pose[1], local[2]]]))[0]
        dist = np.linalg.norm(grid.points - base_s[:2], axis=1)
        miss = float(np.linalg.norm(local[:2] - base_s[:2]))
        return dist < miss - params.repair_radius * cell, (float(local[0]), float(local[1]))
    index = getattr(exc, "index", None)
    if isinstance(exc, CollisionUnavoidable) and index is not None and 0 <= index < len(patch):
        local = surface.to_surface(patch.position[index][None])[0]
        dist = np.linalg.norm(grid.points - local[:2], axis=1)
        earlier = sum(
            1
            for rb, x, y in repairs
            if rb == b and math.hypot(x - local[0], y - local[1]) < REPAIR_NEIGHBOURHOOD
        )
        radius = (params.repair_radius + 1) * cell * 2.0 ** min(earlier, 8)
        return dist > radius, (float(local[0]), float(local[1]))
    contact = surface.to_surface(patch.position[patch.contact])[:, :2]
    near = np.zeros(len(grid.points), dtype=bool)
    for start in range(0, len(contact), 512):  # (N, 512) distances at a time
        part = contact[start : start + 512]
        d = np.linalg.norm(grid.points[:, None, :] - part[None, :, :], axis=2)
        near |= d.min(axis=1) <= cell
    centre = contact.mean(axis=0) if len(contact) else np.zeros(2)
    return ~near, (float(centre[0]), float(centre[1]))


def _verify(plan: Plan) -> None:
    """Run the independent check (:func:`planner.check.check_plan`) on one segment's plan.

    Raises:
        UnreachableWaypoint: at the worst sample of the first failing check that names a
            sample (the plan leaves the surface there: the edge of the base's reach).
        Infeasible: a failing check that names no sample.
    """
    from ..check import CheckTolerances, check_plan

    # a segment covers only its part of the surface: the multi-segment plan's union
    # coverage is what cleanplan check holds to coverage_min
    report = check_plan(
        plan.to_plan_dict(), CheckTolerances(coverage_min=0.0), robot=plan.robot.spec
    )
    if report.passed:
        return
    item = next(it for it in report.items if not it.passed)
    if item.sample is None:
        raise Infeasible(f"segment plan fails the check {item.name}: {item.detail}")
    angles = plan.trajectory.positions[item.sample][None]
    pos, _ = plan.robot.fk_many(angles, plan.tool.offset)
    raise UnreachableWaypoint(-1, -1, pos[0], detail=f"check {item.name} fails: {item.detail}")


def union_coverage(
    plans: Sequence[Plan], surface: Surface, tool: Tool, params: CoverageParams | None = None
) -> float:
    """Covered fraction of ``surface`` by the executed contact samples of all ``plans`` [-]:
    the disc of the tool's width swept along them, as
    :func:`planner.pipeline.executed_coverage` and ``cleanplan check`` measure it."""
    rows = [contact_runs(contact_poses(p.trajectory, p.robot, p.tool), surface) for p in plans]
    rows = [r for r in rows if len(r[1])]
    if not rows:
        return 0.0
    gap = (np.zeros((1, 3)), np.zeros(1, dtype=bool))  # no sweep joins two segments
    parts = [rows[0]]
    for r in rows[1:]:
        parts += [gap, r]
    pts = np.concatenate([p[0] for p in parts])
    contact = np.concatenate([p[1] for p in parts])
    params = CoverageParams() if params is None else params
    return float(coverage(pts, contact, surface, tool, params=params, disc=True).fraction)
