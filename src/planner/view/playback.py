"""Playing a plan in viser: the robot posed at a time, and the controls of the live viewer.

:class:`Player` poses the robot (and the tool marker and the clock label) at a global
plan time; the HTML recording (:mod:`planner.view.html`) and the live controls share it.
:func:`add_controls` adds the live viewer's side panel: a time slider, play/pause at
real-time speed times x0.25 to x4, stepping by stroke, and the current joint values with
their limit ratios.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .robot_meshes import RobotMeshes
from .scene import PlanScene

#: Playback speeds of the live viewer (multiples of real time).
SPEEDS = ("x0.25", "x0.5", "x1", "x2", "x4")
#: Period of the live play loop [s] (about 30 frames per second).
PLAY_PERIOD = 1.0 / 30.0


class Player:
    """The robot of a plan scene, posed at a global time [s]."""

    def __init__(
        self, server, scene: PlanScene, *, progress: Callable[[str], None] | None = None
    ) -> None:
        self.scene = scene
        self.robot = RobotMeshes(server, scene.segments[0].replay, progress=progress)
        self.tool = server.scene.add_icosphere(
            "/plan/tool", radius=0.012, color=(230, 40, 40), position=(0.0, 0.0, 0.0)
        )
        self.clock = server.scene.add_label("/plan/clock", "", position=(0.0, 0.0, 0.0))
        self._segment = 0
        self.time = -1.0
        self.show(0.0)

    def show(self, t: float) -> tuple[int, int]:
        """Pose everything at global time ``t`` [s]; returns (segment, sample)."""
        scene = self.scene
        t = float(np.clip(t, 0.0, scene.duration))
        k, i = scene.segment_at(t)
        seg = scene.segments[k]
        if k != self._segment:
            self.robot.set_base(seg.replay)
            self._segment = k
        self.robot.show(seg.plan.positions[i])
        point = seg.executed[i]
        if np.all(np.isfinite(point)):
            self.tool.position = tuple(float(v) for v in point)
            self.clock.position = tuple(float(v) for v in point + np.array([0.0, 0.0, 0.12]))
        self.clock.text = self.caption(t, k, i)
        self.time = t
        return k, i

    def caption(self, t: float, k: int, i: int) -> str:
        """The clock label: time, stroke and base, numbered from 0 as everywhere else
        (a path's stroke ids, a multi-base plan's ``segments[k]``, the figures, stderr)."""
        scene = self.scene
        stroke = next(
            (n for n, s in enumerate(scene.strokes) if s.start <= t <= s.end and s.segment == k),
            None,
        )
        text = f"t {t:.2f} / {scene.duration:.2f} s"
        last = len(scene.strokes) - 1
        text += f", stroke {stroke} (strokes 0-{last})" if stroke is not None else ", lift"
        if len(scene.segments) > 1:
            text += f", base {k} (bases 0-{len(scene.segments) - 1})"
        return text

    def joint_table(self, k: int, i: int) -> str:
        """Markdown table of the joints at sample ``i`` of segment ``k``: value, the
        position in its range (q - lower) / (upper - lower), 0 and 1 at the limits as in
        the plan figure, and the ratios |v| / v_max and |a| / a_max."""
        seg = self.scene.segments[k]
        plan, info = seg.plan, seg.joints
        rows = ["| joint | q [rad] | q / range | vel | acc |", "|---|---|---|---|---|"]
        for j, name in enumerate(plan.joint_names):
            q, v, a = plan.positions[i, j], plan.velocities[i, j], plan.accelerations[i, j]
            if info.continuous[j]:
                position = "cont."
            else:
                lo, hi = info.lower[j], info.upper[j]
                position = f"{(q - lo) / (hi - lo):.2f}"
            short = name.removeprefix("r_").removesuffix("_joint")
            rows.append(
                f"| {short} | {q:+.3f} | {position} | {abs(v) / plan.velocity_limit[j]:.2f} "
                f"| {abs(a) / plan.acceleration_limit[j]:.2f} |"
            )
        return "\n".join(rows)


def stroke_step(scene: PlanScene, t: float, direction: int) -> float:
    """Start time of the next (``direction`` +1) or previous (-1) stroke from ``t`` [s]."""
    starts = np.array([s.start for s in scene.strokes])
    if starts.size == 0:
        return t
    if direction > 0:
        later = starts[starts > t + 1e-6]
        return float(later[0]) if later.size else float(scene.duration)
    earlier = starts[starts < t - 1e-6]
    return float(earlier[-1]) if earlier.size else 0.0


@dataclass
class Controls:
    """The live side panel's handles, and the event that stops its play loop."""

    slider: object
    play: object
    speed: object
    steps: object
    table: object
    stop: threading.Event


def add_controls(server, player: Player, speed_top: float) -> Controls:
    """The live viewer's side panel (its play loop runs in a daemon thread)."""
    scene = player.scene
    gui = server.gui
    gui.add_markdown(
        f"**{Path(scene.source).name}**  \n{len(scene.segments)} segment(s), {len(scene.strokes)} "
        f"strokes, {scene.duration:.2f} s  \nPath colour: tool speed 0 (dark) to "
        f"{speed_top:.3f} m/s (yellow); blue: planned path; surface: strokes per cell."
    )
    slider = gui.add_slider("time [s]", 0.0, scene.duration, 0.01, 0.0)
    play = gui.add_checkbox("play", False)
    speed = gui.add_dropdown("speed", SPEEDS, initial_value="x1")
    steps = gui.add_button_group("stroke", ("previous", "next"))
    table = gui.add_markdown(player.joint_table(0, 0))
    stop = threading.Event()

    @slider.on_update
    def _(_event) -> None:
        k, i = player.show(slider.value)
        table.content = player.joint_table(k, i)

    @steps.on_click
    def _(_event) -> None:
        direction = 1 if steps.value == "next" else -1
        slider.value = stroke_step(scene, slider.value, direction)

    def loop() -> None:
        last = time.monotonic()
        while not stop.wait(PLAY_PERIOD):
            now = time.monotonic()
            if play.value:
                factor = float(speed.value.removeprefix("x"))
                t = slider.value + (now - last) * factor
                at_end = t >= scene.duration
                slider.value = scene.duration if at_end else round(t, 3)
                if at_end:  # after the last frame is shown: a reader of play sees it
                    play.value = False
            last = now

    threading.Thread(target=loop, name="cleanplan-view-play", daemon=True).start()
    return Controls(slider, play, speed, steps, table, stop)
