"""Seeded simulator of kinesthetic cleaning demonstrations (the paper's Fig. 3).

A simulated demonstration cleans a flat rectangular training surface with several
contact strokes ("repetitions"): it rests above the first stroke, then for every
stroke descends onto the surface (entry), moves along the application axis in
contact, rises (exit) and, in the air, lifts over to the next stroke; then it rests.
Straight strokes for the sweeper, squeegee, lint roller and duster; spiral loops
(a trochoid: the tool circles while progressing) for the sponge; a zigzag (a
rounded triangle wave across the stroke while progressing) for the scrubber.
Hand tremor, slow wander, pressing depth, speed fluctuation and sensor noise are
added; every random draw comes from ``numpy.random.default_rng(seed)``.

Notation, in the training-surface frame:
    a: application coordinate [m], along ``application_axis`` ("x" or "y");
    r: repetition coordinate [m], along the other axis;
    z: height above the surface [m];
    u, v: stroke-local coordinates [m], u along the stroke direction d, v across (n);
    s: arc length along a stroke's contact path [m].
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from .demonstration import Demonstration
from .errors import InvalidInput
from .surface import Surface

TOOLS = ("sweeper", "squeegee", "lint_roller", "duster", "sponge", "scrubber")
STYLES = ("straight", "spiral", "zigzag")
TOOL_CLASS = {
    "sweeper": "unidirectional",
    "squeegee": "unidirectional",
    "lint_roller": "unidirectional",
    "duster": "omnidirectional",
    "sponge": "omnidirectional",
    "scrubber": "omnidirectional",
}
#: Footprint width across the working direction [m] (copy of robots/tools.yaml `width`).
TOOL_WIDTH = {
    "sweeper": 0.20,
    "squeegee": 0.25,
    "lint_roller": 0.10,
    "duster": 0.12,
    "sponge": 0.09,
    "scrubber": 0.10,
}
#: Footprint depth along the working direction [m] (copy of robots/tools.yaml `depth`).
TOOL_DEPTH = {
    "sweeper": 0.04,
    "squeegee": 0.02,
    "lint_roller": 0.03,
    "duster": 0.06,
    "sponge": 0.06,
    "scrubber": 0.06,
}
_DEFAULT_STYLE = {"sponge": "spiral", "scrubber": "zigzag"}
#: Extra entropy word that separates random_case's draws from simulate's own stream.
RANDOM_CASE_STREAM = 7919
#: random_case's table corner box [m]: (x, y, z) ranges in front of the robot at table height.
RANDOM_ORIGIN_BOX = ((0.3, 0.7), (-0.9, 0.2), (0.55, 0.85))
#: random_case's lowest lift height range [m]: some demonstrators barely lift (3 cm).
RANDOM_LIFT_LOW = (0.03, 0.06)
#: random_case's spread of lift heights above the lowest [m].
RANDOM_LIFT_SPAN = (0.02, 0.08)
#: Chance of a partial last stroke in random_case [-]: common, but not the rule.
RANDOM_PARTIAL_PROBABILITY = 0.3
#: Chance of irregular sampling in random_case [-].
RANDOM_IRREGULAR_PROBABILITY = 0.3


class InvalidSimulation(InvalidInput, ValueError):
    """Arguments that cannot make a demonstration (unknown tool, illegal style...)."""


@dataclass(frozen=True)
class SimParams:
    """Every number of the simulated demonstrator (SI units)."""

    tremor_amplitude: float = 0.002
    """Bound of the summed hand tremor per axis [m]: "a few mm" of physiological tremor."""
    tremor_frequency: tuple[float, float] = (2.0, 6.0)
    """Band of the tremor components [Hz]: a few Hz, lowered by the arm's inertia."""
    tremor_components: int = 3
    """Sinusoids summed per tremor axis [-]: enough to look irregular, still smooth."""
    wander_amplitude: float = 0.003
    """Slow cross-stroke drift of the hand [m]: a human stroke is not ruler-straight."""
    wander_frequency: float = 0.25
    """Frequency of that drift [Hz]: about one bow per stroke."""
    sensor_noise: float = 0.0005
    """Standard deviation of position measurement noise [m] (joint encoders + kinematics)."""
    orientation_noise: float = 0.001
    """Standard deviation of orientation measurement noise per axis [rad]."""
    tilt_tremor: float = 0.01
    """Tilt of the tool by tremor, bound [rad]: the contact z wobbles around the normal."""
    air_tilt: float = 0.06
    """Extra tilt while off the surface [rad]: the hand relaxes the tool's attitude in the air."""
    air_tilt_frequency: float = 0.4
    """Frequency of that slow tilt [Hz]."""
    yaw_wobble: float = 0.02
    """Slow rotation about the normal, bound [rad]."""
    press_amplitude: float = 0.001
    """Variation of the contact height while pressed [m]: the tool is pressed, +-1 mm."""
    press_frequency: tuple[float, float] = (0.5, 2.0)
    """Band of the pressing variation [Hz]: slow changes of hand pressure."""
    air_blend: float = 0.3
    """Time over which air tremor fades in after lift-off / out before touch-down [s]."""
    speed_fluctuation: float = 0.3
    """Relative speed variation along a stroke by tremor [-]; < 1 keeps strokes monotone."""
    speed_variation: float = 0.15
    """Relative per-stroke variation of the nominal speed [-]: strokes are not identical."""
    stroke_speed: float = 0.08
    """Speed of straight strokes [m/s]: a kinesthetic demo drags the PR2 arm slowly."""
    pattern_speed: float = 0.15
    """Tangential speed along spiral and zigzag paths [m/s]."""
    ramp_duration: float = 0.6
    """Time to accelerate from rest to stroke speed, and to stop [s]."""
    lift_height_range: tuple[float, float] = (0.04, 0.10)
    """Heights of the lifts between strokes [m]: several cm, drawn per lift."""
    transfer_arc: float = 0.02
    """Extra height at the middle of a transfer in the air [m]: the hand arcs over."""
    transfer_speed: float = 0.25
    """Mean horizontal speed of a transfer between strokes [m/s]."""
    min_transfer_duration: float = 1.0
    """Shortest transfer [s]: a human pauses to re-aim even for a short shift."""
    entry_duration: float = 1.0
    """Duration of the descent onto the surface [s]."""
    exit_duration: float = 1.0
    """Duration of the rise off the surface [s]."""
    entry_run: float = 0.02
    """Horizontal travel along the stroke during entry and exit [m]: a diagonal approach."""
    rest_duration: float = 2.0
    """Rest above the surface at the start and end of the recording [s]."""
    timing_jitter: float = 0.2
    """Relative variation of entry, exit, transfer and rest durations [-]."""
    spiral_radius: float = 0.025
    """Loop radius of the sponge's spiral [m] (capped by the stroke spacing)."""
    spiral_pitch: float = 0.05
    """Progress per loop along the stroke [m]."""
    max_pitch_per_radius: float = 2.0
    """Pitch <= this x radius [-]: keeps 2*pi*radius / pitch >= pi, visibly looping."""
    zigzag_amplitude: float = 0.025
    """Half peak-to-peak of the scrubber's zigzag across the stroke [m] (capped by spacing)."""
    zigzag_period: float = 0.05
    """Progress per zigzag cycle along the stroke [m]."""
    zigzag_rounding: float = 0.95
    """Triangle-wave sharpness in (0, 1) [-]: 1 is sharp corners; a hand rounds them."""
    min_cycles: int = 4
    """Fewest full pattern cycles in a full stroke [-] (the extraction needs several)."""
    min_partial_cycles: int = 2
    """Fewest pattern cycles in a partial stroke [-]."""
    min_pattern_amplitude: float = 0.008
    """Smallest spiral radius / zigzag amplitude accepted [m]: below, it looks straight."""
    partial_fraction: tuple[float, float] = (0.4, 0.7)
    """Part of the full length a partial stroke covers [-]."""
    edge_clearance: float = 0.01
    """Contact point stays half the tool depth plus this inside the ends of a stroke [m]."""
    repetition_margin: float = 0.012
    """Contact point stays this far inside the side edges [m]: > tremor + wander + noise."""
    spacing_ratio: tuple[float, float] = (0.6, 0.9)
    """Stroke spacing / tool width accepted by the default repetitions [-]: strokes overlap."""
    target_spacing_ratio: float = 0.75
    """Preferred spacing / tool width for the default repetitions [-]."""
    repetitions_range: tuple[int, int] = (2, 12)
    """Fewest and most strokes of a default demonstration [-]."""
    min_stroke_fraction: float = 0.5
    """Angled strokes may shrink to this part of the free length before it is an error [-]."""
    angle_shrink_step: float = 0.95
    """Factor by which angled strokes are shortened per try until they fit [-]."""
    min_stroke_length: float = 0.05
    """Shortest full stroke progress [m]: below, the surface is too small for the tool."""
    slow_components: int = 2
    """Sinusoids summed for slow signals (wander, pressing, air tilt, yaw) [-]."""
    slow_band: tuple[float, float] = (0.6, 1.4)
    """Band of slow signals relative to their nominal frequency [-]."""
    curve_resolution: float = 0.001
    """Spacing of the dense path polyline that is resampled by arc length [m]."""
    sampling_jitter: float = 0.3
    """Irregular sampling: each dt is (1 +- this) / rate [-]; < 1 keeps time increasing."""
    drop_fraction: float = 0.01
    """Irregular sampling: part of the samples dropped [-] (a few lost messages)."""


@dataclass(frozen=True, eq=False)
class SimulatedDemo:
    """A simulated demonstration with its ground truth.

    Attributes:
        demonstration: contact-frame poses in the world frame, N samples.
        surface: the training surface.
        truth: JSON-able ground truth (see :func:`simulate`).
        contact: True for samples of the contact strokes, shape (N,).
        stroke: contact-stroke index of each sample, -1 in the air, shape (N,).
        clean_position: world positions without sensor noise, shape (N, 3) [m].
    """

    demonstration: Demonstration
    surface: Surface
    truth: dict
    contact: np.ndarray = field(repr=False)
    stroke: np.ndarray = field(repr=False)
    clean_position: np.ndarray = field(repr=False)

    def __post_init__(self) -> None:
        for arr in (self.contact, self.stroke, self.clean_position):
            arr.setflags(write=False)


@dataclass(frozen=True)
class _Phase:
    t0: float
    t1: float
    contact: bool
    stroke: int
    fn: Callable[[np.ndarray], np.ndarray]  # absolute times (k,) -> (a, r, z) rows (k, 3)


def default_style(tool: str) -> str:
    """The paper's pattern for ``tool``: spiral (sponge), zigzag (scrubber), else straight."""
    _check_choice("tool", tool, TOOLS)
    return _DEFAULT_STYLE.get(tool, "straight")


def valid_repetitions(tool: str, extent: float, params: SimParams = SimParams()) -> list[int]:
    """Stroke counts whose spacing ``extent / n`` is within ``params.spacing_ratio`` x width."""
    _check_choice("tool", tool, TOOLS)
    lo, hi = params.repetitions_range
    w = TOOL_WIDTH[tool]
    return [
        n
        for n in range(lo, hi + 1)
        if params.spacing_ratio[0] <= extent / n / w <= params.spacing_ratio[1]
    ]


def default_repetitions(tool: str, extent: float, params: SimParams = SimParams()) -> int:
    """Stroke count for a repetition-axis ``extent`` [m]: spacing nearest target x width."""
    lo, hi = params.repetitions_range
    candidates = valid_repetitions(tool, extent, params) or list(range(lo, hi + 1))
    target = params.target_spacing_ratio * TOOL_WIDTH[tool]
    return min(candidates, key=lambda n: (abs(extent / n - target), n))


def _check_choice(name: str, value: object, options: tuple) -> None:
    if value not in options:
        raise InvalidSimulation(f"must be one of {options}, got {value!r}", field=name)


def _minjerk(x: np.ndarray) -> np.ndarray:
    """Quintic smoothstep on [0, 1] with zero velocity and acceleration at both ends."""
    x = np.clip(x, 0.0, 1.0)
    return x**3 * (10.0 - 15.0 * x + 6.0 * x**2)


def _sines(rng: np.random.Generator, amp: float, band: tuple[float, float], k: int):
    """A smooth random signal t -> sum of k sinusoids in ``band`` [Hz], |value| <= amp."""
    freqs = rng.uniform(band[0], band[1], k)
    phases = rng.uniform(0.0, 2.0 * math.pi, k)
    weights = rng.dirichlet(np.ones(k)) * amp
    return lambda t: np.sin(np.multiply.outer(t, 2 * math.pi * freqs) + phases) @ weights


def _speed_profile(length: float, speed: float, ramp: float):
    """Duration [s] and s(tau) [m] of a rest-to-rest motion over ``length`` at ``speed``."""
    ramp = min(ramp, length / speed)
    dur = length / speed + ramp
    s_ramp = 0.5 * speed * ramp

    def s_up(tau: np.ndarray) -> np.ndarray:
        x = np.clip(tau, 0.0, ramp)
        return 0.5 * speed * (x - ramp / math.pi * np.sin(math.pi * x / ramp))

    def s_of(tau: np.ndarray) -> np.ndarray:
        tau = np.clip(tau, 0.0, dur)
        cruise = s_ramp + speed * np.clip(tau - ramp, 0.0, dur - 2 * ramp)
        return np.where(
            tau < ramp, s_up(tau), np.where(tau > dur - ramp, length - s_up(dur - tau), cruise)
        )

    return dur, s_of


def _local_curve(
    style: str, progress: float, cycles: int, amp: float, sense: float, p: SimParams
) -> tuple[np.ndarray, np.ndarray]:
    """Dense stroke-local path (u, v), each shape (K,) [m], starting at (0, 0)."""
    if style == "spiral":
        k = int(math.ceil(cycles * (2 * math.pi * amp + progress / cycles) / p.curve_resolution))
        phi = np.linspace(0.0, 2 * math.pi * cycles, max(k, 8 * cycles) + 1)
        u = progress * phi / (2 * math.pi * cycles) + amp * (1.0 - np.cos(phi))
        return u, sense * amp * np.sin(phi)
    k = int(math.ceil((progress + 4 * amp * cycles) / p.curve_resolution))
    u = np.linspace(0.0, progress, max(k, 2) + 1)
    if style == "straight":
        return u, np.zeros_like(u)
    c = p.zigzag_rounding
    tri = np.arcsin(c * np.sin(2 * math.pi * u * cycles / progress)) / math.asin(c)
    return u, sense * amp * tri


def _sample_times(duration: float, rate: float, irregular: bool, rng, p: SimParams) -> np.ndarray:
    if not irregular:
        return np.arange(int(math.floor(duration * rate)) + 1) / rate
    n_est = int(duration * rate / (1.0 - p.sampling_jitter)) + 2
    dt = (1.0 + rng.uniform(-p.sampling_jitter, p.sampling_jitter, n_est)) / rate
    t = np.concatenate([[0.0], np.cumsum(dt)])
    t = t[t <= duration]
    n_drop = max(1, int(round(p.drop_fraction * t.size)))
    drop = rng.choice(np.arange(1, t.size - 1), size=n_drop, replace=False)
    return np.delete(t, drop)


#: The bundled samples' training surface: a 0.30 x 0.40 m patch the PR2's right arm reaches.
SAMPLE_SURFACE = Surface(size=(0.30, 0.40), origin=(0.38, -0.50, 0.65), yaw=0.0)
#: Arguments of :func:`simulate` for each bundled sample (``src/extraction/samples/<tool>.csv``).
#: Axes "y" for tools 1-3 as in the paper, "x" for the duster and scrubber; the sweeper and
#: squeegee take 3 overlapping strokes (spacing 0.4-0.5 x width) so that every sample lasts
#: about 30 s or more, as a human demonstration does.
SAMPLES: dict[str, dict] = {
    "sweeper": {"seed": 101, "application_axis": "y", "repetitions": 3},
    "squeegee": {"seed": 102, "application_axis": "y", "application_sign": -1, "repetitions": 3},
    "lint_roller": {"seed": 103, "application_axis": "y", "repetition_sign": -1},
    "duster": {"seed": 104, "application_axis": "x"},
    "sponge": {"seed": 105, "application_axis": "y"},
    "scrubber": {"seed": 106, "application_axis": "x", "repetition_sign": -1},
}


def sample_demo(tool: str) -> SimulatedDemo:
    """The bundled sample demonstration of ``tool`` (what ``scripts/simulate_demos.py`` writes)."""
    _check_choice("tool", tool, TOOLS)
    return simulate(tool, surface=SAMPLE_SURFACE, style=default_style(tool), **SAMPLES[tool])


def _move(t0: float, dur: float, p0, p1, arc: float = 0.0) -> Callable[[np.ndarray], np.ndarray]:
    """Rest-to-rest straight motion from p0 to p1 (a, r, z) [m], z raised by ``arc`` mid-way."""
    p0, p1 = np.asarray(p0, dtype=float), np.asarray(p1, dtype=float)

    def fn(t: np.ndarray) -> np.ndarray:
        x = _minjerk((t - t0) / dur)
        out = p0 + np.outer(x, p1 - p0)
        out[:, 2] += arc * np.sin(math.pi * x)
        return out

    return fn


def _contact(t0: float, dur: float, s_of, path: np.ndarray, delta) -> Callable:
    """Contact stroke along ``path`` (rows s, a, r), time-warped by ``delta`` (monotone)."""
    d0, d1 = delta(np.array([t0, t0 + dur]))

    def fn(t: np.ndarray) -> np.ndarray:
        tau = (t - t0) + delta(t) - d0 - (t - t0) / dur * (d1 - d0)
        s = s_of(tau)
        a, r = np.interp(s, path[0], path[1]), np.interp(s, path[0], path[2])
        return np.column_stack([a, r, np.zeros_like(s)])

    return fn


def simulate(
    tool: str,
    *,
    seed: int,
    style: str | None = None,
    surface: Surface | None = None,
    application_axis: str = "y",
    application_sign: int = 1,
    repetition_sign: int = 1,
    repetitions: int | None = None,
    rate: float = 100.0,
    boustrophedon: bool = False,
    stroke_angle: float = 0.0,
    partial_stroke: bool = False,
    irregular_sampling: bool = False,
    lift_height: float | None = None,
    params: SimParams = SimParams(),
) -> SimulatedDemo:
    """Simulate one kinesthetic demonstration of cleaning ``surface`` with ``tool``.

    Args:
        tool: one of :data:`TOOLS`.
        seed: seed of ``numpy.random.default_rng``; same arguments -> identical arrays.
        style: "straight", "spiral" or "zigzag"; default :func:`default_style`.
            Uni-directional tools allow only "straight".
        surface: the training surface; default :data:`SAMPLE_SURFACE`.
        application_axis: surface axis the strokes run along, "x" or "y".
        application_sign: +1 / -1, direction of the (first) stroke along that axis.
        repetition_sign: +1 / -1, direction in which strokes follow along the other axis.
        repetitions: number of contact strokes; default :func:`default_repetitions`.
        rate: nominal sample rate [Hz].
        boustrophedon: alternate stroke directions (omni-directional tools only).
        stroke_angle: in-plane angle of the strokes off the application axis [rad],
            |angle| < pi/4; strokes are shortened to stay on the surface.
        partial_stroke: the last stroke covers only part of the length.
        irregular_sampling: jittered sample intervals and a few dropped samples.
        lift_height: height of every lift [m]; default drawn per lift from
            ``params.lift_height_range``.
        params: the demonstrator's numbers.

    Returns:
        The demonstration (world frame, time from 0, strictly increasing), the
        surface, per-sample contact / stroke labels and the truth dict: tool,
        tool_class, style, application_axis, application_sign, repetition_axis,
        repetition_sign, repetitions, partial_strokes, boustrophedon, stroke_angle,
        seed, plus stroke_signs, repetition_spacing [m], stroke_length (extent of a
        full stroke along its direction [m]), pattern, contact_intervals [[t0, t1]]
        [s], lift_heights [m], rate [Hz], irregular_sampling, duration [s],
        n_samples, surface.

    Raises:
        InvalidSimulation (a ValueError): unknown names, an illegal combination
            (style or boustrophedon for a uni-directional tool), or a surface too
            small for the strokes.
    """
    p = params
    style = _validate(
        tool,
        style,
        application_axis,
        application_sign,
        repetition_sign,
        rate,
        boustrophedon,
        stroke_angle,
        lift_height,
    )
    surface = SAMPLE_SURFACE if surface is None else surface
    rng = np.random.default_rng(seed)
    ia = 0 if application_axis == "x" else 1
    R = surface.size[1 - ia]
    n = default_repetitions(tool, R, p) if repetitions is None else int(repetitions)
    if n < 1:
        raise InvalidSimulation(f"must be >= 1, got {repetitions}", field="repetitions")
    signs = [application_sign * (-1 if boustrophedon and i % 2 else 1) for i in range(n)]
    sense = float(rng.choice([-1.0, 1.0]))
    frac = float(rng.uniform(*p.partial_fraction)) if partial_stroke else None
    lay = _layout(
        tool, style, surface, ia, signs, repetition_sign, float(stroke_angle), frac, sense, p
    )
    speed = p.pattern_speed if style != "straight" else p.stroke_speed
    speeds = speed * (1.0 + rng.uniform(-p.speed_variation, p.speed_variation, n))
    heights = (
        np.full(n + 1, float(lift_height))
        if lift_height is not None
        else rng.uniform(*p.lift_height_range, n + 1)
    )
    phases = _timeline(lay.strokes, speeds, heights, rng, p)
    times = _sample_times(phases[-1].t1, rate, irregular_sampling, rng, p)
    ar_z, contact, stroke = _evaluate(phases, times)
    intervals = [(ph.t0, ph.t1) for ph in phases if ph.contact]
    w_air = _air_weight(times, intervals, p)
    d0 = lay.strokes[0][0]
    _add_hand_motion(ar_z, times, w_air, d0, rng, p)
    clean = surface.to_world(ar_z[:, [0, 1, 2]] if ia == 0 else ar_z[:, [1, 0, 2]])
    position = clean + rng.normal(0.0, p.sensor_noise, clean.shape)
    quat = _orientation(times, w_air, surface, ia, d0, rng, p)

    demo = Demonstration(times, position, quat, source=f"<simulated {tool} seed {seed}>")
    truth = {
        "tool": tool,
        "tool_class": TOOL_CLASS[tool],
        "style": style,
        "application_axis": application_axis,
        "application_sign": int(application_sign),
        "repetition_axis": "xy"[1 - ia],
        "repetition_sign": int(repetition_sign),
        "repetitions": n,
        "partial_strokes": [n - 1] if partial_stroke else [],
        "boustrophedon": bool(boustrophedon),
        "stroke_angle": float(stroke_angle),
        "seed": int(seed),
        "stroke_signs": [int(v) for v in signs],
        "repetition_spacing": R / n,
        "stroke_length": float(np.ptp(lay.strokes[0][1][1:].T @ d0)),
        "pattern": None
        if style == "straight"
        else {
            "amplitude": lay.amplitude,
            "period": lay.progress / lay.cycles,
            "cycles": lay.cycles,
            "sense": int(sense),
        },
        "contact_intervals": [[float(a), float(b)] for a, b in intervals],
        "lift_heights": [float(h) for h in heights],
        "rate": float(rate),
        "irregular_sampling": bool(irregular_sampling),
        "duration": float(times[-1]),
        "n_samples": int(times.size),
        "surface": surface.to_dict(),
    }
    return SimulatedDemo(demo, surface, truth, contact, stroke, clean)


def _validate(tool, style, axis, a_sign, r_sign, rate, boustrophedon, angle, lift) -> str:
    """Check simulate's arguments; returns the style (default resolved)."""
    _check_choice("tool", tool, TOOLS)
    style = default_style(tool) if style is None else style
    _check_choice("style", style, STYLES)
    _check_choice("application_axis", axis, ("x", "y"))
    _check_choice("application_sign", a_sign, (1, -1))
    _check_choice("repetition_sign", r_sign, (1, -1))
    uni = TOOL_CLASS[tool] == "unidirectional"
    if uni and style != "straight":
        raise InvalidSimulation(
            f"{tool} is uni-directional: only 'straight' strokes", field="style"
        )
    if uni and boustrophedon:
        raise InvalidSimulation(
            f"{tool} is uni-directional: it cannot stroke both ways", field="boustrophedon"
        )
    if not (math.isfinite(rate) and rate > 0):
        raise InvalidSimulation(f"must be > 0 [Hz], got {rate}", field="rate")
    if not (math.isfinite(angle) and abs(angle) < math.pi / 4):
        raise InvalidSimulation(f"|angle| must be < pi/4 [rad], got {angle}", field="stroke_angle")
    if lift is not None and not (math.isfinite(lift) and lift > 0):
        raise InvalidSimulation(f"must be > 0 [m], got {lift}", field="lift_height")
    return style


@dataclass(frozen=True)
class _Layout:
    """Stroke geometry: per stroke (direction d (2,), dense path rows (s, a, r) (3, K))."""

    strokes: list[tuple[np.ndarray, np.ndarray]]
    amplitude: float  # spiral radius / zigzag amplitude [m], 0 for straight
    cycles: int  # pattern cycles of a full stroke
    progress: float  # progress of a full stroke along its direction [m]


def _layout(tool, style, surface, ia, signs, r_sign, theta, frac, sense, p) -> _Layout:
    """Place the strokes: centred, ``R / n`` apart, inside the surface by the margins."""
    A, R = surface.size[ia], surface.size[1 - ia]
    n = len(signs)
    spacing = R / n
    m_a, m_r = TOOL_DEPTH[tool] / 2 + p.edge_clearance, p.repetition_margin
    amp, cycles = 0.0, 1
    if style != "straight":
        room = (spacing / 2 - m_r) / (2.0 if theta else 1.0)
        amp = min(p.spiral_radius if style == "spiral" else p.zigzag_amplitude, room)
        if amp < p.min_pattern_amplitude:
            raise InvalidSimulation(
                f"spacing {spacing:.3f} m leaves a {style} of {amp:.4f} m; use fewer repetitions",
                field="repetitions",
            )
    progress = A - 2 * m_a - (2 * amp if style == "spiral" else 0.0)
    if progress < p.min_stroke_length:
        raise InvalidSimulation(
            f"surface extent {A} m along the application axis is too short for the {tool}",
            field="surface",
        )
    if style != "straight":
        period = (
            min(p.spiral_pitch, p.max_pitch_per_radius * amp)
            if style == "spiral"
            else p.zigzag_period
        )
        cycles = max(p.min_cycles, int(round(progress / period)))
    r_c = [(i + 0.5) * spacing if r_sign > 0 else R - (i + 0.5) * spacing for i in range(n)]

    def build(prog: float) -> list[tuple[np.ndarray, np.ndarray]]:
        u_full, _ = _local_curve(style, prog, cycles, amp, sense, p)
        out = []
        for i in range(n):
            prog_i, cyc_i = prog, cycles
            if frac is not None and i == n - 1:
                if style == "straight":
                    prog_i = frac * prog
                else:
                    cyc_i = max(p.min_partial_cycles, int(round(frac * cycles)))
                    prog_i = prog * cyc_i / cycles
            u, v = _local_curve(style, prog_i, cyc_i, amp, sense, p)
            d = signs[i] * np.array([math.cos(theta), math.sin(theta)])
            start = np.array([A / 2, r_c[i]]) - 0.5 * u_full.max() * d
            ar = start + np.outer(u, d) + np.outer(v, [-d[1], d[0]])
            s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(ar, axis=0).T))])
            out.append((d, np.vstack([s, ar.T])))
        return out

    def fits(strokes) -> bool:
        a = np.concatenate([path[1] for _, path in strokes])
        r = np.concatenate([path[2] for _, path in strokes])
        eps = 1e-9  # float round-off of the placement arithmetic [m]
        return bool(
            a.min() >= m_a - eps
            and a.max() <= A - m_a + eps
            and r.min() >= m_r - eps
            and r.max() <= R - m_r + eps
        )

    prog = progress
    strokes = build(prog)
    while not fits(strokes):
        if not theta or prog < p.min_stroke_fraction * progress:
            raise InvalidSimulation(
                f"{n} strokes at angle {theta:.3f} rad do not fit on the surface {surface.size}",
                field="stroke_angle",
            )
        prog *= p.angle_shrink_step
        strokes = build(prog)
    return _Layout(strokes, amp, cycles, prog)


def _timeline(strokes, speeds, heights, rng, p: SimParams) -> list[_Phase]:
    """Rest, then per stroke entry / contact / exit / transfer, then rest (contiguous)."""
    k = p.tremor_components
    fw = rng.uniform(*p.tremor_frequency, k)
    fw_phase = rng.uniform(0.0, 2 * math.pi, k)
    fw_w = rng.dirichlet(np.ones(k)) * p.speed_fluctuation / (2 * math.pi * fw)

    def delta(t: np.ndarray) -> np.ndarray:
        """Time warp of the strokes [s]; |d delta / dt| <= speed_fluctuation."""
        return np.sin(np.multiply.outer(t, 2 * math.pi * fw) + fw_phase) @ fw_w

    def jit(base: float) -> float:
        return base * (1.0 + rng.uniform(-p.timing_jitter, p.timing_jitter))

    phases: list[_Phase] = []
    t = 0.0

    def add(dur: float, contact: bool, stroke: int, fn) -> None:
        nonlocal t
        phases.append(_Phase(t, t + dur, contact, stroke, fn))
        t += dur

    run = p.entry_run
    d0, path0 = strokes[0]
    hover = np.array([*(path0[1:, 0] - run * d0), heights[0]])
    dur = jit(p.rest_duration)
    add(dur, False, -1, _move(t, dur, hover, hover))
    for i, (d, path) in enumerate(strokes):
        begin, end = path[1:, 0], path[1:, -1]
        above = np.array([*(begin - run * d), heights[i]])
        dur = jit(p.entry_duration)
        add(dur, False, -1, _move(t, dur, above, [*begin, 0.0]))
        dur, s_of = _speed_profile(float(path[0, -1]), float(speeds[i]), p.ramp_duration)
        add(dur, True, i, _contact(t, dur, s_of, path, delta))
        lifted = np.array([*(end + run * d), heights[i + 1]])
        dur = jit(p.exit_duration)
        add(dur, False, -1, _move(t, dur, [*end, 0.0], lifted))
        if i + 1 < len(strokes):
            nd, npath = strokes[i + 1]
            nxt = np.array([*(npath[1:, 0] - run * nd), heights[i + 1]])
            dist = float(np.hypot(*(nxt[:2] - lifted[:2])))
            dur = jit(max(p.min_transfer_duration, dist / p.transfer_speed))
            add(dur, False, -1, _move(t, dur, lifted, nxt, p.transfer_arc))
        else:
            dur = jit(p.rest_duration)
            add(dur, False, -1, _move(t, dur, lifted, lifted))
    return phases


def _evaluate(phases: list[_Phase], times: np.ndarray):
    """Nominal (a, r, z) (N, 3) [m], contact mask (N,) and stroke index (N,) at ``times``."""
    N = times.size
    ar_z = np.empty((N, 3))
    contact = np.zeros(N, dtype=bool)
    stroke = np.full(N, -1, dtype=int)
    idx = np.clip(np.searchsorted([ph.t0 for ph in phases], times, side="right") - 1, 0, None)
    for k, ph in enumerate(phases):
        m = idx == k
        ar_z[m] = ph.fn(times[m])
        contact[m] = ph.contact
        stroke[m] = ph.stroke
    return ar_z, contact, stroke


def _air_weight(times: np.ndarray, intervals, p: SimParams) -> np.ndarray:
    """0 in contact, rising smoothly to 1 within ``air_blend`` of touch-down / lift-off."""
    dist = np.full(times.size, np.inf)
    for c0, c1 in intervals:
        dist = np.minimum(dist, np.maximum(np.maximum(c0 - times, times - c1), 0.0))
    return _minjerk(dist / p.air_blend)


def _add_hand_motion(ar_z, times, w_air, d0, rng, p: SimParams) -> None:
    """Add tremor (3-D in the air; across the stroke in contact), wander and pressing."""
    k = p.tremor_components
    trem = [_sines(rng, p.tremor_amplitude, p.tremor_frequency, k)(times) for _ in range(3)]
    band = (p.slow_band[0] * p.wander_frequency, p.slow_band[1] * p.wander_frequency)
    wander = _sines(rng, p.wander_amplitude, band, p.slow_components)(times)
    press = _sines(rng, p.press_amplitude, p.press_frequency, p.slow_components)(times)
    n0 = np.array([-d0[1], d0[0]])
    ar_z[:, :2] += np.outer(w_air * trem[0], d0) + np.outer(trem[1] + wander, n0)
    ar_z[:, 2] += w_air * trem[2] + (1.0 - w_air) * press


def _orientation(times, w_air, surface: Surface, ia: int, d0, rng, p: SimParams) -> np.ndarray:
    """Contact-frame quaternions (x, y, z, w), shape (N, 4): z normal, x along stroke 0."""
    x_s = np.zeros(3)
    x_s[ia], x_s[1 - ia] = d0[0], d0[1]
    z_s = np.array([0.0, 0.0, 1.0])
    base = Rotation.from_matrix(surface.rotation @ np.column_stack([x_s, np.cross(z_s, x_s), z_s]))
    k, c = p.tremor_components, p.slow_components
    band = (p.slow_band[0] * p.air_tilt_frequency, p.slow_band[1] * p.air_tilt_frequency)
    tilt = [
        _sines(rng, p.tilt_tremor, p.tremor_frequency, k)(times)
        + w_air * _sines(rng, p.air_tilt, band, c)(times)
        for _ in range(2)
    ]
    yaw = _sines(rng, p.yaw_wobble, band, c)(times)
    rotvec = np.column_stack([*tilt, yaw]) + rng.normal(0.0, p.orientation_noise, (times.size, 3))
    quat = (base * Rotation.from_rotvec(rotvec)).as_quat()
    return quat * np.where(quat @ base.as_quat() < 0.0, -1.0, 1.0)[:, None]


def random_case(
    seed: int,
    *,
    sizes: tuple[float, float] = (0.3, 0.9),
    max_yaw: float = 0.2,
    params: SimParams = SimParams(),
) -> SimulatedDemo:
    """A random demonstration for seeded test suites (never boustrophedon, never angled).

    Draws the tool, a style that suits its class, both axes and signs, the surface
    (L, W uniform in ``sizes`` [m], yaw uniform in [-max_yaw, max_yaw] [rad], origin
    in :data:`RANDOM_ORIGIN_BOX`), a stroke count from :func:`valid_repetitions`,
    sometimes a partial last stroke, the lift-height range and sometimes irregular
    sampling.
    """
    rng = np.random.default_rng([int(seed), RANDOM_CASE_STREAM])
    tool = TOOLS[int(rng.integers(len(TOOLS)))]
    style = "straight" if TOOL_CLASS[tool] == "unidirectional" else STYLES[int(rng.integers(3))]
    L, W = rng.uniform(sizes[0], sizes[1], 2)
    yaw = rng.uniform(-max_yaw, max_yaw)
    origin = tuple(rng.uniform(lo, hi) for lo, hi in RANDOM_ORIGIN_BOX)
    surface = Surface(size=(L, W), origin=origin, yaw=yaw)
    axis = ("x", "y")[int(rng.integers(2))]
    a_sign, r_sign = (int(v) for v in rng.choice([-1, 1], 2))
    extent = W if axis == "x" else L
    options = valid_repetitions(tool, extent, params) or [default_repetitions(tool, extent, params)]
    reps = int(rng.choice(options))
    low = rng.uniform(*RANDOM_LIFT_LOW)
    lifts = dataclasses.replace(
        params, lift_height_range=(low, low + rng.uniform(*RANDOM_LIFT_SPAN))
    )
    partial = bool(rng.random() < RANDOM_PARTIAL_PROBABILITY)
    irregular = bool(rng.random() < RANDOM_IRREGULAR_PROBABILITY)
    return simulate(
        tool,
        seed=seed,
        style=style,
        surface=surface,
        application_axis=axis,
        application_sign=a_sign,
        repetition_sign=r_sign,
        repetitions=reps,
        partial_stroke=partial,
        irregular_sampling=irregular,
        params=lifts,
    )
