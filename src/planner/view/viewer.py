"""``cleanplan view`` as a function: build a file's scene in viser, serve it or write the page.

Inputs, by their ``format``: a plan (``cleanplan.joint_trajectory/1``) or a multi-base
plan (``cleanplan.multi_plan/1``) plays; a reach map (``cleanplan.reach/1``) and a
pattern with its demonstration (``cleanplan.pattern/1`` and ``demo``) are still scenes
(:mod:`planner.view.reach_scene`, :mod:`planner.view.demo_scene`).
"""

from __future__ import annotations

import contextlib
import io
import socket
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..checks.plan_file import MULTI_FORMAT, TRAJECTORY_FORMAT, read_json
from ..errors import InvalidConfig
from ..interrupts import raise_if_interrupted
from .drawing import draw_plan
from .html import check_page_target, record, write_page
from .playback import Player, add_controls
from .scene import PlanScene, ViewParams, load_plan_scene

REACH_FORMAT = "cleanplan.reach/1"
PATTERN_FORMAT = "cleanplan.pattern/1"


def _quiet():
    """viser prints its banner to stdout, where cleanplan writes only results."""
    return contextlib.redirect_stdout(io.StringIO())


class PortInUse(InvalidConfig):
    """The viewer's port is taken (exit 2)."""


@dataclass
class ViewSession:
    """A built scene: the server, and for plans the player and the speed scale.

    Attributes:
        server: the ``viser.ViserServer``.
        url: where a browser shows it.
        kind: ``"plan"``, ``"reach"`` or ``"demo"``.
        player: the plan's player (``None`` for still scenes).
        speed_top: top of the tool-speed colour scale [m/s] (plans).
        camera: the initial camera.
        html: the written ``index.html``, or ``None``.
    """

    server: object
    url: str
    kind: str
    camera: Camera
    player: Player | None = None
    speed_top: float = 0.0
    html: Path | None = None
    controls: object = None

    def add_controls(self):
        """The live side panel of a plan (:func:`planner.view.playback.add_controls`)."""
        if self.player is not None and self.controls is None:
            self.controls = add_controls(self.server, self.player, self.speed_top)
        return self.controls

    def stop(self) -> None:
        """Stop the play loop and the server."""
        if self.controls is not None:
            self.controls.stop.set()
        with _quiet():
            self.server.stop()


def _require_servable(host: str) -> None:
    """InvalidConfig (field ``--host``) when ``host`` is no address of this machine: viser
    would start its server thread, fail in it, and leave the command waiting forever."""
    try:
        infos = socket.getaddrinfo(host, None, type=socket.SOCK_STREAM)
    except (socket.gaierror, UnicodeError) as exc:
        raise InvalidConfig(
            f"{host!r} is not a host name or address ({exc}); 127.0.0.1 serves this "
            "machine, 0.0.0.0 every interface",
            field="--host",
        ) from None
    family, _, _, _, address = infos[0]
    with socket.socket(family, socket.SOCK_STREAM) as probe:
        try:
            probe.bind((address[0], 0))
        except OSError as exc:
            raise InvalidConfig(
                f"cannot serve on {host} ({exc.strerror or exc}): not an address of this "
                "machine; 127.0.0.1 serves this machine, 0.0.0.0 every interface",
                field="--host",
            ) from None


def start_server(host: str, port: int, params: ViewParams | None = None):
    """A viser server on exactly ``host:port`` (port 0: any free port), lit as ``params`` say.

    Raises:
        PortInUse: ``port`` is taken (viser itself would move to the next free one).
    """
    import viser

    _require_servable(host)
    with _quiet():
        server = viser.ViserServer(host=host, port=port, verbose=False)
    if port and server.get_port() != port:
        with _quiet():
            server.stop()
        raise PortInUse(f"port {port} on {host} is in use; choose another with --port")
    server.scene.set_up_direction("+z")
    # Shadow maps cost more than the rest of the scene in software WebGL (headless
    # browsers, virtual machines) and show little here: the robot stands on no floor.
    server.scene.configure_default_lights(cast_shadow=False)
    if not (params or ViewParams()).environment_map:
        server.scene.configure_environment_map(hdri=None)
    return server


def _format(data: dict, source: str | None) -> str:
    fmt = data.get("format")
    known = (TRAJECTORY_FORMAT, MULTI_FORMAT, REACH_FORMAT, PATTERN_FORMAT)
    if fmt not in known:
        raise InvalidConfig(
            f"not a plan, reach map or pattern: format {fmt!r}, expected one of {', '.join(known)}",
            source=source,
            field="format",
        )
    return str(fmt)


@dataclass(frozen=True)
class Camera:
    """The initial camera: eye and target in W [m], up direction, vertical field of view [rad]."""

    position: np.ndarray
    look_at: np.ndarray
    up: np.ndarray
    fov: float


#: Vertical field of view of the initial camera [rad].
CAMERA_FOV = np.deg2rad(50.0)
#: Direction from the target to the initial camera: in front of the robot, to its right, above.
CAMERA_DIRECTION = np.array([1.2, -1.0, 0.8]) / np.linalg.norm([1.2, -1.0, 0.8])


def _look_at(server, target: np.ndarray, distance: float) -> Camera:
    """Put the initial camera ``distance`` [m] from ``target``, looking at it."""
    camera = Camera(
        target + distance * CAMERA_DIRECTION, target, np.array([0.0, 0.0, 1.0]), CAMERA_FOV
    )
    server.initial_camera.position = tuple(float(v) for v in camera.position)
    server.initial_camera.look_at = tuple(float(v) for v in camera.look_at)
    server.initial_camera.up = tuple(float(v) for v in camera.up)
    server.initial_camera.fov = float(camera.fov)
    return camera


def build_view(
    path: str | Path,
    *,
    host: str = "127.0.0.1",
    port: int = 0,
    robot: str | Path | None = None,
    demo: str | Path | None = None,
    params: ViewParams | None = None,
    progress: Callable[[str], None] | None = None,
    demo_topic: str | None = None,
    load_params=None,
) -> ViewSession:
    """Read ``path``, start a viser server and build its scene (``demo_topic`` and
    ``load_params``: how ``demo`` is read, as ``load_demonstration``'s ``topic`` and
    ``params``).

    Raises:
        InvalidConfig: not a viewable file, a missing mesh, a port in use.
    """
    say = progress or (lambda _m: None)
    params = params or ViewParams()
    data, source, _ = read_json(path)
    fmt = _format(data, source)
    if fmt == PATTERN_FORMAT and demo is None:
        raise InvalidConfig(
            "a pattern is viewed with its demonstration: add --demo DEMO.csv", source=source
        )
    if fmt != PATTERN_FORMAT and demo is not None:
        raise InvalidConfig("--demo goes with a pattern JSON only", source=source)
    server = start_server(host, port, params)  # a port in use: refused before any work
    try:
        scene = None
        if fmt in (TRAJECTORY_FORMAT, MULTI_FORMAT):
            say(f"view: replaying {source}")
            scene = load_plan_scene(path, params, robot=robot)
        url = f"http://{'localhost' if host in ('127.0.0.1', '0.0.0.0') else host}:{server.get_port()}"
        if scene is not None:
            player = Player(server, scene, progress=say)
            top = draw_plan(server, scene)
            plan = scene.surface
            x, y, _ = (float(v) for v in plan.base_pose)
            centre = plan.surface_origin + 0.5 * np.r_[plan.surface_size, 0.0]
            target = 0.6 * centre + 0.4 * np.array([x, y, 0.8])
            camera = _look_at(server, target, 2.0)
            return ViewSession(server, url, "plan", camera, player, top)
        if fmt == REACH_FORMAT:
            from .reach_scene import draw_reach

            target = draw_reach(server, data, source, robot=robot, params=params, progress=say)
            return ViewSession(server, url, "reach", _look_at(server, target, 2.4))
        from .demo_scene import draw_demo

        target = draw_demo(
            server, data, source, demo, topic=demo_topic, load_params=load_params, progress=say
        )
        return ViewSession(server, url, "demo", _look_at(server, target, 1.2))
    except BaseException:
        with _quiet():
            server.stop()
        raise


def write_html(session: ViewSession, out: str | Path, title: str, *, progress=None) -> Path:
    """Record the session's scene (and, for a plan, its motion) into the page folder ``out``."""
    say = progress or (lambda _m: None)
    player = session.player
    if player is None:
        recording = record(session.server, np.zeros(0), lambda _t: None)
    else:
        rate = player.scene.params.recording_rate
        times = np.arange(0.0, player.scene.duration + 0.5 / rate, 1.0 / rate)
        times = np.minimum(times, player.scene.duration)
        say(f"view: recording {times.size} frames at {rate:g} Hz")
        recording = record(session.server, times, player.show, progress=say)
        player.show(0.0)
    session.html = write_page(recording, out, title)
    say(f"view: wrote {session.html} ({len(recording) / 1e6:.1f} MB recording)")
    return session.html


def view(
    path: str | Path,
    *,
    port: int = 8080,
    host: str = "127.0.0.1",
    html: str | Path | None = None,
    robot: str | Path | None = None,
    demo: str | Path | None = None,
    params: ViewParams | None = None,
    progress: Callable[[str], None] | None = None,
    serve: bool = True,
    demo_topic: str | None = None,
    load_params=None,
) -> ViewSession:
    """``cleanplan view``: with ``html``, write the page and stop; else serve until Ctrl-C.

    Returns:
        The session (stopped, unless ``serve`` is False and no page was asked for).

    Raises:
        InvalidConfig: ``html`` may not be written (checked before any work, see
            :func:`planner.view.html.check_page_target`), or the input is not viewable.
        KeyboardInterrupt: Ctrl-C while serving (the server is stopped first; the CLI
            exits 130).
    """
    if html is not None:
        check_page_target(html, inputs=(path, robot, demo))
    session = build_view(
        path,
        host=host,
        port=0 if html is not None else port,
        robot=robot,
        demo=demo,
        params=params,
        progress=progress,
        demo_topic=demo_topic,
        load_params=load_params,
    )
    if html is not None:
        try:
            write_html(session, html, Path(path).name, progress=progress)
        finally:
            session.stop()
        return session
    session.add_controls()
    if not serve:
        return session
    try:
        raise_if_interrupted()  # a Ctrl-C the scene's libraries swallowed while it loaded
        if progress:
            progress(f"view: open {session.url} in a browser (Ctrl-C to stop)")
        session.server.sleep_forever()  # until Ctrl-C: KeyboardInterrupt (the CLI's 130)
    finally:
        session.stop()
    return session


def scene_of(session: ViewSession) -> PlanScene | None:
    """The plan scene of a session, or ``None`` for still scenes."""
    return None if session.player is None else session.player.scene
