"""The simulated demonstrator's tools and numbers: tool tables, :class:`SimParams`, stroke counts.

The tool tables copy what the simulator needs of ``robots/tools.yaml`` (class,
footprint width and depth); :class:`SimParams` holds every number of the simulated
hand (tremor, speeds, lifts, pattern sizes, margins) in SI units.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import InvalidInput

__all__ = [
    "STYLES",
    "TOOLS",
    "TOOL_CLASS",
    "TOOL_DEPTH",
    "TOOL_WIDTH",
    "DEFAULT_SIM_PARAMS",
    "InvalidSimulation",
    "SimParams",
    "check_choice",
    "default_repetitions",
    "default_style",
    "valid_repetitions",
]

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
    turn_speed: float = 0.05
    """Speed of a turn that stays on the surface between two strokes [m/s] (no lift)."""
    min_turn_duration: float = 0.6
    """Shortest turn on the surface [s]: the hand slows down and changes direction."""
    scrub_radius: tuple[float, float] = (0.02, 0.04)
    """Radius of circles / half-stroke of back-and-forth scrubbing in place [m]."""
    scrub_cycles: tuple[int, int] = (6, 14)
    """Periods of a scrub in place [-]."""
    scrub_drift: float = 0.005
    """Net drift of the scrubbing spot over the whole scrub [m]: the hand does not stay put."""
    press_force: tuple[float, float] = (5.0, 15.0)
    """Normal force of a wipe [N], drawn per demonstration."""
    force_noise: float = 0.3
    """Standard deviation of the force sensor's noise per axis [N]."""
    force_offset: float = 1.0
    """Bound of the force sensor's offset per axis [N] (an uncalibrated zero)."""
    force_transient: float = 0.6
    """Touch-down spike, as a part of the press force, decaying in ``force_transient_time``."""
    force_transient_time: float = 0.05
    """Decay time of the touch-down spike [s]."""
    friction: float = 0.3
    """Friction coefficient: tangential force along the motion / normal force [-]."""
    entry_duration: float = 1.0
    """Duration of the descent onto the surface [s]."""
    exit_duration: float = 1.0
    """Duration of the rise off the surface [s]."""
    touchdown_depth: float = 0.004
    """Depth below the surface the hand aims its descent at, and starts its rise from [m].

    The part stops the tool where the descent meets it, so the tool touches down still
    moving (a few cm/s), and it leaves the surface already rising once the pressing is
    released: a pressed tool neither lands nor takes off at rest. 0 gives the soft
    landing of a rest-to-rest move, whose touch-down cannot be seen in the positions."""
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


#: The defaults, shared (the dataclass is frozen).
DEFAULT_SIM_PARAMS = SimParams()


def default_style(tool: str) -> str:
    """The paper's pattern for ``tool``: spiral (sponge), zigzag (scrubber), else straight."""
    check_choice("tool", tool, TOOLS)
    return _DEFAULT_STYLE.get(tool, "straight")


def valid_repetitions(
    tool: str, extent: float, params: SimParams = DEFAULT_SIM_PARAMS
) -> list[int]:
    """Stroke counts whose spacing ``extent / n`` is within ``params.spacing_ratio`` x width."""
    check_choice("tool", tool, TOOLS)
    lo, hi = params.repetitions_range
    w = TOOL_WIDTH[tool]
    return [
        n
        for n in range(lo, hi + 1)
        if params.spacing_ratio[0] <= extent / n / w <= params.spacing_ratio[1]
    ]


def default_repetitions(tool: str, extent: float, params: SimParams = DEFAULT_SIM_PARAMS) -> int:
    """Stroke count for a repetition-axis ``extent`` [m]: spacing nearest target x width."""
    lo, hi = params.repetitions_range
    candidates = valid_repetitions(tool, extent, params) or list(range(lo, hi + 1))
    target = params.target_spacing_ratio * TOOL_WIDTH[tool]
    return min(candidates, key=lambda n: (abs(extent / n - target), n))


def check_choice(name: str, value: object, options: tuple) -> None:
    if value not in options:
        raise InvalidSimulation(f"must be one of {options}, got {value!r}", field=name)
