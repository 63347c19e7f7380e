"""What the viewer shows of a plan, as arrays: no browser, no viser (the testable part).

A plan (one joint trajectory, or a ``cleanplan.multi_plan/1`` of segments played in
order) becomes a :class:`PlanScene`: one :class:`SegmentScene` per trajectory with its
samples on one global clock, the executed contact path from forward kinematics (the
same :class:`planner.checks.replay.Replay` that ``cleanplan check`` uses), the tool
speed along it, the strokes, and a heat map of how many strokes wiped each cell of the
surface (the check's disc footprint, :func:`planner.checks.sweep.covered_cells`).

Frames: ``W`` world, ``S`` surface (origin at a corner, z the outward normal).
Notation: N samples of a segment, n trajectory joints.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from extraction.runs import true_runs

from ..checks.contact import surface_rotation, to_surface
from ..checks.plan_file import MULTI_FORMAT, PlanData, parse_plan, read_json
from ..checks.replay import JointInfo, Replay
from ..checks.sweep import covered_cells
from ..errors import InvalidConfig
from ..export.plan_input import require_executable


@dataclass(frozen=True)
class ViewParams:
    """Settings of the viewer's scene and of the HTML recording.

    Attributes:
        recording_rate: frames per second of plan time in the ``--html`` recording [Hz];
            10 Hz keeps a 90 s plan's recording to a few MB and still shows each
            stroke's motion (a PR2 stroke lasts 5-7 s).
        heat_resolution: cell size of the coverage heat map [m]; 1 cm shows a 9 cm
            sponge's overlap between strokes and keeps a 1 m^2 table to 10 000 cells.
        table_depth: the table drawn under the surface extends this far below it [m];
            the check's ``table_depth`` default.
        path_lift: paths are drawn this far above the surface along its normal [m], so
            that the table does not hide them.
        environment_map: light the scene with viser's bundled environment map too;
            off by default because its prefiltering takes about 20 s in software WebGL
            (headless browsers, virtual machines without a GPU), where the default
            lights alone draw the scene at once.
    """

    recording_rate: float = 10.0
    heat_resolution: float = 0.01
    table_depth: float = 0.05
    path_lift: float = 0.002
    environment_map: bool = False

    def __post_init__(self) -> None:
        for name in ("recording_rate", "heat_resolution", "table_depth"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and np.isfinite(value) and value > 0):
                raise InvalidConfig(f"must be a positive number, got {value!r}", field=name)


@dataclass(frozen=True)
class Stroke:
    """One run of contact samples: global start and end time [s] and its segment."""

    start: float
    end: float
    segment: int


@dataclass(frozen=True)
class SegmentScene:
    """One trajectory of the plan, on the plan's global clock.

    Attributes:
        plan: the parsed trajectory.
        replay: its forward kinematics.
        offset: global time of its first sample [s].
        time: global time of each sample, shape (N,) [s].
        executed: contact point of every sample by FK in W, shape (N, 3) [m].
        speed: tool (contact-point) speed, shape (N,) [m/s].
        joints: the URDF's limits of the trajectory joints.
    """

    plan: PlanData
    replay: Replay
    offset: float
    time: np.ndarray
    executed: np.ndarray
    speed: np.ndarray
    joints: JointInfo


@dataclass(frozen=True)
class PlanScene:
    """Everything the viewer draws and plays for one plan file.

    Attributes:
        source: the plan file.
        segments: the trajectories, played in order.
        strokes: every stroke in play order.
        heat: strokes that wiped each surface cell, shape (nx, ny) [-]; cell (i, j) is
            centred at ((i + 0.5) L / nx, (j + 0.5) W / ny) in S.
        planned: the planned contact path (path CSV) in W, shape (M, 3) [m], and its
            contact flags, shape (M,), or ``None`` when no path file is beside the plan.
        params: the settings used.
    """

    source: str
    segments: tuple[SegmentScene, ...]
    strokes: tuple[Stroke, ...]
    heat: np.ndarray
    planned: tuple[np.ndarray, np.ndarray] | None
    params: ViewParams = field(repr=False)

    @property
    def duration(self) -> float:
        """Global time of the last sample [s]."""
        return float(self.segments[-1].time[-1])

    @property
    def surface(self) -> PlanData:
        """The first segment's plan, which carries the surface of every segment."""
        return self.segments[0].plan

    def segment_at(self, t: float) -> tuple[int, int]:
        """(segment, sample) shown at global time ``t`` [s]: the last sample at or before it."""
        k = 0
        for i, seg in enumerate(self.segments):
            if t >= seg.offset:
                k = i
        time = self.segments[k].time
        i = int(np.clip(np.searchsorted(time, t + 1e-9, side="right") - 1, 0, time.size - 1))
        return k, i


def load_plan_scene(
    path: str | Path,
    params: ViewParams | None = None,
    *,
    planned_path: str | Path | None = None,
    robot: str | Path | None = None,
) -> PlanScene:
    """Read a plan file and compute what the viewer shows.

    Args:
        path: a ``cleanplan.joint_trajectory/1`` or ``cleanplan.multi_plan/1`` file.
        params: viewer settings (defaults when ``None``).
        planned_path: the path CSV the plan was made from; by default
            ``<stem>.path.csv`` beside ``<stem>.plan.json`` when it exists.
        robot: a robot YAML whose URDF replaces the plan's ``robot.urdf`` (a plan made
            where its URDF lives elsewhere); ``None`` keeps the plan's.

    Raises:
        InvalidConfig: not a plan, or a plan whose robot cannot be rebuilt.
    """
    params = params or ViewParams()
    data, source, folder = read_json(path)
    if robot is not None:
        data = with_urdf(data, robot_urdf(robot))
    plans = parse_plan(data, source, folder)
    multi = len(plans) > 1 or data.get("format") == MULTI_FORMAT
    for k, plan in enumerate(plans):  # a NaN or a time that does not increase: refused
        require_executable(plan, source, f"segments[{k}].trajectory." if multi else "")
    segments, strokes = [], []
    offset = 0.0
    for k, plan in enumerate(plans):
        replay = Replay.from_plan(plan)
        origin, _ = replay.contact_frames(plan.positions)
        time = plan.time - plan.time[0] + offset
        speed = _speed(origin, plan.time)
        segments.append(
            SegmentScene(plan, replay, offset, time, origin, speed, replay.joint_info())
        )
        for start, end in _runs(plan.contact):
            strokes.append(Stroke(float(time[start]), float(time[end]), k))
        offset = float(time[-1])
    heat = _heat(segments, params.heat_resolution)
    planned = _planned_path(Path(path), planned_path)
    return PlanScene(str(path), tuple(segments), tuple(strokes), heat, planned, params)


def robot_urdf(robot: str | Path) -> str:
    """The URDF reference of a robot (a bundled name or a YAML; validated by loading it)."""
    from ..robot import load_robot

    return load_robot(robot).file_reference("urdf")


def with_urdf(data: dict, urdf: str) -> dict:
    """A copy of a plan mapping whose trajectories name ``urdf`` as their ``robot.urdf``."""

    def patch(trajectory: dict) -> dict:
        if not isinstance(trajectory, dict) or not isinstance(trajectory.get("robot"), dict):
            return trajectory
        return {**trajectory, "robot": {**trajectory["robot"], "urdf": urdf}}

    if isinstance(data.get("segments"), list):
        segments = [
            {**s, "trajectory": patch(s.get("trajectory"))} if isinstance(s, dict) else s
            for s in data["segments"]
        ]
        return {**data, "segments": segments}
    return patch(data)


def _speed(points: np.ndarray, time: np.ndarray) -> np.ndarray:
    """Speed of a sampled point path, shape (N,) [m/s] (0 where undefined)."""
    if points.shape[0] < 2:
        return np.zeros(points.shape[0])
    velocity = np.gradient(points, time, axis=0)
    speed = np.linalg.norm(velocity, axis=1)
    return np.where(np.isfinite(speed), speed, 0.0)


def _runs(flags: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) index of every run of True in ``flags``."""
    return [(a, b - 1) for a, b in true_runs(flags)]


def _heat(segments: list[SegmentScene], resolution: float) -> np.ndarray:
    """Strokes that wiped each cell of the (first segment's) surface, shape (nx, ny)."""
    plan = segments[0].plan
    heat = None
    for seg in segments:
        points = to_surface(plan, seg.executed)
        for start, end in _runs(seg.plan.contact):
            flags = np.zeros(seg.plan.contact.shape, dtype=bool)
            flags[start : end + 1] = True
            cells = covered_cells(
                points, flags, plan.surface_size, seg.plan.tool_width, resolution
            ).astype(np.int32)
            heat = cells if heat is None else heat + cells
    if heat is None:
        heat = covered_cells(
            np.zeros((0, 3)), np.zeros(0, bool), plan.surface_size, 1.0, resolution
        ).astype(np.int32)
    return heat


def _planned_path(
    plan_path: Path, given: str | Path | None
) -> tuple[np.ndarray, np.ndarray] | None:
    """The path CSV's contact-frame positions and contact flags, or ``None``."""
    if given is None:
        name = plan_path.name
        stem = name[: -len(".plan.json")] if name.endswith(".plan.json") else plan_path.stem
        candidate = plan_path.with_name(stem + ".path.csv")
        if not candidate.is_file():
            return None
        given = candidate
    from ..path import load_path

    path = load_path(given)
    return np.asarray(path.position, dtype=float), np.asarray(path.contact, dtype=bool)


def surface_corners(plan: PlanData) -> np.ndarray:
    """The surface rectangle's corners in W, counter-clockwise from the origin, shape (4, 3) [m]."""
    rotation = surface_rotation(plan)
    length, width = (float(v) for v in plan.surface_size)
    local = np.array([[0, 0, 0], [length, 0, 0], [length, width, 0], [0, width, 0]], dtype=float)
    return plan.surface_origin + local @ rotation.T
