"""The parameters of extraction and loading: every threshold, its default and its reason.

:class:`LoadParams` (plausibility checks of a demonstration file) and
:class:`ExtractionParams` (the learning method). Both are frozen dataclasses in SI
units; ``docs/parameters.md`` is generated from them. Every other module of
:mod:`extraction` imports its parameters from here, so the imports run one way.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from .errors import InvalidInput
from .plain import plain

__all__ = [
    "DEFAULT_LOAD_PARAMS",
    "EXTRACTION_RANGES",
    "JSON_DECIMALS",
    "ExtractionParams",
    "LoadParams",
    "jsonable",
]


#: Ranges of the extraction parameters that set how much work or memory an extraction
#: takes, or that are shares [unit of the field]: RANSAC draws up to 50x the default
#: (each draw scores every candidate sample: 10 000 draws of ~800 samples are 64 MB),
#: re-fits up to 100 (they converge in one or two), shares within [0, 1].
EXTRACTION_RANGES = {
    "estimate_ransac_iterations": (1, 10_000),
    "estimate_refits": (0, 100),
    "shape_iterations": (0, 100),
    "shape_cell_quantile": (0.0, 1.0),
    "contact_lift_fraction": (0.0, 1.0),
    "reversal_fraction": (0.0, 1.0),
    "outlier_max_samples": (0, 100),
}


@dataclass(frozen=True)
class LoadParams:
    """Thresholds of the plausibility checks. All have a reason; none is tuned per file.

    Attributes:
        min_samples: fewest samples accepted [-]. Ten poses cannot show even one stroke
            and a lift; fewer means a truncated or wrong file.
        quaternion_norm_tolerance: largest accepted | |q| - 1 | [-]. Sensor and ROS
            quaternions are unit to ~1e-6, and a CSV with 6 decimals is unit to ~1e-5,
            so 1e-3 accepts both and catches real errors (w-only, degrees, typos).
        max_plausible_coordinate: largest |x|, |y| or |z| accepted [m]. The PR2 reaches
            about 1 m from its base; 10 m means millimetres or a wrong frame.
        max_plausible_extent: largest range of x, y or z over the demonstration [m].
            No arm demonstration spans 10 m; a larger span means millimetres.
        max_plausible_sample_interval: largest median time step accepted [s]. A
            demonstration sampled slower than 1 Hz cannot resolve a stroke, so a larger
            step means milliseconds or nanoseconds.
        max_plausible_duration: longest demonstration accepted [s]. A cleaning
            demonstration lasts seconds to minutes; over an hour means the wrong unit.
        bag_stamp: time source in a bag: ``"header"`` (``header.stamp``, the time of
            the measurement) or ``"log"`` (the time the recorder received it), for
            publishers that leave the header stamp empty.
        wrench_topic: the bag's ``geometry_msgs/WrenchStamped`` topic that gives the
            force: ``""`` (the default) takes the bag's only one, and refuses a bag with
            several (which sensor is the tool's is the user's to say); ``"none"`` reads
            no force (contact from the height).
        max_wrench_gap: how much of the poses' time span, at either end, a bag's wrench
            stamps may leave uncovered [s]. The force is interpolated at the pose
            times; a wrench on another clock (simulated time, stamps left at 0) or
            recorded over part of the poses would be held at its end values instead.
            0.1 s is a few samples of any force/torque sensor (100 Hz to 1 kHz).
    """

    min_samples: int = 10
    quaternion_norm_tolerance: float = 1e-3
    max_plausible_coordinate: float = 10.0
    max_plausible_extent: float = 10.0
    max_plausible_sample_interval: float = 1.0
    max_plausible_duration: float = 3600.0
    bag_stamp: Literal["header", "log"] = "header"
    wrench_topic: str = ""
    max_wrench_gap: float = 0.1

    def __post_init__(self) -> None:
        require_field_types(self)
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if isinstance(value, int | float) and not (math.isfinite(value) and value > 0):
                raise InvalidInput(f"must be finite and > 0, got {plain(value)}", field=f.name)
        if self.bag_stamp not in ("header", "log"):
            raise InvalidInput(
                f"must be 'header' or 'log', got {self.bag_stamp!r}", field="bag_stamp"
            )
        if not isinstance(self.wrench_topic, str):
            raise InvalidInput(
                f"must be a topic name, '' or 'none', got {self.wrench_topic!r}",
                field="wrench_topic",
            )


def require_field_types(params: Any) -> None:
    """:class:`InvalidInput` naming the first field of a params dataclass whose value is
    not of its default's kind: a number for a number (``"0.01"`` is not), a whole number
    for a count, true or false for a switch, text for a name (a Python caller's typo is
    named, not a bare TypeError deep inside, or a string that fails at load time)."""
    for f in dataclasses.fields(params):
        value, default = getattr(params, f.name), f.default
        if isinstance(default, bool):
            ok, kind = isinstance(value, bool | np.bool_), "true or false"
        elif isinstance(default, int):
            ok = isinstance(value, int | np.integer) and not isinstance(value, bool | np.bool_)
            kind = "a whole number"
        elif isinstance(default, float):
            ok = isinstance(value, int | float | np.integer | np.floating) and not isinstance(
                value, bool | np.bool_
            )
            kind = "a number"
        elif isinstance(default, str):
            ok, kind = isinstance(value, str), "text"
        else:
            continue
        if not ok:
            raise InvalidInput(f"must be {kind}, got {value!r}", field=f.name)


#: The defaults, shared (the dataclass is frozen).
DEFAULT_LOAD_PARAMS = LoadParams()

#: Decimals kept for floats in parameters and diagnostics (JSON-stable) [-].
JSON_DECIMALS = 9


@dataclass(frozen=True)
class ExtractionParams:
    """Every threshold of the extraction, with its default and reason. SI units."""

    lift_min_height: float = 0.008
    """[m] smallest z prominence of a lift-off peak in any recording: the pressing and
    tremor in contact stay within a few mm, so a clean 1 cm lift still counts."""
    lift_noise_factor: float = 8.0
    """[-] a lift's prominence is at least this times the contact height noise (sigma)."""
    lift_relative_prominence: float = 0.15
    """[-] a lift's prominence is at least this part of the recording's largest lift: a
    1.5 cm bump of the contact height is not a lift when the real lifts are 30 cm."""
    lift_clear_height: float = 0.03
    """[m] a peak at least this prominent that does not carry on a stroke (the motion
    returns, shifts across or turns back around it) is a lift-off however high the
    recording's largest: a 3.5 cm lift between strokes is one beside a 30 cm lift, while a
    2.5 cm bump of the contact height, wiped through, is not."""
    contact_height: float = 0.01
    """[m] samples within this of z = 0 are contact candidates (fiducial error ~5 mm)."""
    contact_lift_fraction: float = 0.5
    """[-] with low lifts, the contact band narrows to this part of the smallest lift
    kept (a 1 cm lift must not stay inside a 1 cm band)."""
    slope_window: float = 0.2
    """[s] sliding window of the z slope: long enough to average sensor noise."""
    slope_threshold: float = 0.05
    """[m/s] |z slope| above this is entry/exit motion; in contact it stays near 0."""
    contact_edge_window: float = 0.1
    """[s] heights this long before the height band's edge enter the fit of a touch-down
    (after it, for a lift-off): the end of the descent, whose speed makes the kink."""
    contact_edge_search: float = 0.4
    """[s] the touch-down (lift-off) is looked for this long inside the band's edge, and
    the heights up to there enter its fit: the band is entered some 0.1-0.3 s before a
    descending tool touches."""
    contact_edge_min_speed: float = 0.01
    """[m/s] smallest change of the normal speed at a fitted touch-down or lift-off; a
    weaker kink (a tool set down at rest) leaves the band's edge where it is."""
    max_contact_gap: float = 0.2
    """[s] shorter breaks of steady contact inside a stroke are glitches and are bridged."""
    min_application_duration: float = 0.3
    """[s] a shorter contact is an accidental touch, not a stroke."""
    min_application_length: float = 0.03
    """[m] in-plane extent under which a contact is a press, not a stroke."""
    reversal_smoothing: float = 0.6
    """[s] moving-average window of the in-plane path before looking for reversals of
    continuous contact: it averages out loops and zigzags (about 1 s per cycle)."""
    reversal_min_length: float = 0.10
    """[m] a leg of continuous contact between reversals is a stroke when at least this
    long; shorter back-and-forth is scrubbing (a loop's back-step is a few cm)."""
    reversal_fraction: float = 0.3
    """[-] a reversal's prominence is also at least this part of the contact's travel,
    so that a partial last leg still counts and the back-step of a loop does not."""
    reversal_trim: float = 0.15
    """[-] part of a leg's extent cut at each turning end: the shift across at a turn is
    not part of a stroke."""
    leg_min_duration_ratio: float = 0.35
    """[-] a leg of continuous contact lasting less than this part of the median leg is a
    return or a turn (a hover back to the next stroke's start), not a stroke."""
    leg_max_angle: float = math.radians(15.0)
    """[rad] legs of continuous contact further than this (median) from their common
    direction are scribbles, not a raster."""
    leg_bend_smoothing: float = 1.5
    """[s] moving-average window of a leg before measuring its bend: longer than a loop
    or zigzag cycle (about 1 s), so the pattern does not count as bending."""
    leg_bend_window_fraction: float = 0.5
    """[-] that window is at most this part of the leg's duration: a window as long as a
    fast leg (a 25 cm leg wiped in 1 s) averages its ends together, and its chord
    shrinks to nothing."""
    leg_max_bend: float = 0.16
    """[-] legs whose smoothed path strays from its chord by more than this part of its
    length (median) are scribbles: a stroke is straight at the stroke scale."""
    scrub_min_correlation: float = 0.4
    """[-] autocorrelation a period of scrubbing in place needs (1 is exactly periodic)."""
    scrub_min_periods: float = 3.0
    """[-] scrubbing in place shows at least this many periods."""
    scrub_max_progress: float = 0.2
    """[-] net progress per period, as a part of the motion's amplitude, under which a
    periodic contact is in place (a travelling loop advances about its own size)."""
    partial_lift_height: float = 0.006
    """[m] z bump inside one contact stroke that shows an attempted (too low) lift."""
    median_height_tolerance: float = 0.005
    """[m] repetitions whose median z is further from the median are filtered (paper III-E i)."""
    max_length_ratio: float = 1.8
    """[-] repetitions lasting longer than this times the median are filtered (paper III-E ii)."""
    unidirectional_threshold: float = 0.02
    """[m] detrended peak-to-peak cross-stroke motion under which the tool is uni-directional."""
    middle_fraction: float = 0.5
    """[-] part of a repetition (in time, centred) kept as a uni-directional pattern."""
    pause_speed: float = 0.02
    """[m/s] a stroke slower than this (and than a quarter of its median speed; positions
    averaged over ``slope_window``) for longer than ``pause_duration`` pauses: its clock
    stops, so that the middle portion is the middle of the motion, not the pause (a 1 s
    stop mid-stroke made a 3 cm pattern of a 20 cm one)."""
    pause_duration: float = 0.25
    """[s] shortest pause; the slow turn at a stroke's end is shorter."""
    peak_prominence: float = 0.01
    """[m] prominence of a repetition-direction peak that starts an omni-directional cycle."""
    zero_displacement_tolerance: float = 0.005
    """[m] |net application progress| at or below this is zero (Algorithm 2)."""
    variance_outlier_z: float = 3.0
    """[-] robust z-score of a candidate's variance in a or r beyond which it is an outlier."""
    variance_scale_floor: float = 0.25
    """[-] floor of the variance spread, as a fraction of the median (identical candidates)."""
    min_outlier_candidates: int = 3
    """[-] fewer candidates than this give no meaningful spread: no outlier rejection."""
    max_axis_angle: float = math.radians(10.0)
    """[rad] without PCA, strokes further than this from a surface axis are rejected."""
    use_pca: bool = True
    """Rotate into the strokes' principal axis (paper Sec. V) instead of assuming axis-parallel."""
    max_drift_correction: float = math.radians(15.0)
    """[rad] with PCA, the stroke frame is turned by the median drift of whole omni cycles
    (loops bias the principal axis of a short stroke); a larger drift is not a bias: kept."""
    min_strokes: int = 2
    """[-] the method needs repetitions: at least this many contact strokes."""
    centreline_percentile: float = 5.0
    """[%] a stroke's centreline is the midpoint of this and the opposite percentile of r:
    robust to noise spikes and to loops cut mid-way by the trimming."""
    min_repetition_spacing: float = 0.005
    """[m] median shift between strokes below which they wipe the same strip: the pattern is
    learned, and synthesis takes the spacing from the tool's footprint."""
    min_samples: int = 10
    """[-] fewer samples cannot hold an entry, an application and an exit."""
    outlier_speed: float = 5.0
    """[m/s] a step faster than this (and at least ``outlier_jump`` long) that the
    tracker jumps back from within ``outlier_max_samples`` is a tracking outlier (a
    marker swap), replaced before extraction: a hand wipes at up to about 1 m/s."""
    outlier_jump: float = 0.02
    """[m] shortest step into a tracking outlier: sensor noise at 1 kHz steps a few mm."""
    outlier_max_samples: int = 3
    """[-] longest run of samples replaced as a tracking outlier (0: none); a longer
    excursion is taken for motion."""
    shape_cell: float = 0.02
    """[m] cell of the lower envelope the part's shape is fitted to (about a tool's size)."""
    shape_cell_quantile: float = 0.25
    """[-] a cell's envelope height is this quantile of its samples' heights: low (the tool
    rests on the part; hovering above it is higher) but not the minimum, whose bias
    grows with the number of samples and would warp the fit by millimetres."""
    shape_min_cell_samples: int = 3
    """[-] fewer samples in a cell give no envelope point (a single noisy sample)."""
    shape_max_slope: float = 1.0
    """[-] motion along the normal steeper than this times the in-plane speed (45 deg) is
    a descent or a rise, not contact with a part (which is never that steep here)."""
    shape_min_normal_speed: float = 0.05
    """[m/s] slower motion along the normal is not a descent or a rise (as
    ``slope_threshold``: in contact the height changes slowly)."""
    shape_fit_tolerance: float = 0.003
    """[m] envelope cells within this above the fitted shape are kept (the end of a
    descent, slowing down a few mm above the part, is not)."""
    shape_lift_body: float = 0.7
    """[-] the samples of a lift-off within this part of its prominence below its peak are
    in the air (not in the part's envelope), however slowly the tool rose."""
    shape_outlier_sigma: float = 3.0
    """[-] envelope cells further above the fitted shape than the residuals' median plus
    this many robust sigmas (MAD) drop out of the next fit: cells only crossed in the air
    (a transfer, a slow low lift), however many there are."""
    shape_iterations: int = 8
    """[-] robust re-fits of the part's shape (cells crossed only in the air drop out; at
    most 100, ``EXTRACTION_RANGES``)."""
    shape_min_cells: int = 25
    """[-] a curved part needs at least this many envelope cells in its fit (4x the six
    coefficients): a scrub over one spot is too small to show a shape."""
    shape_flat_rms: float = 0.001
    """[m] the part is flat while the plane leaves at most this RMS residual on the
    envelope (sensor noise and pressing leave 0.5-0.9 mm on flat parts; a part bent by
    2-3 cm leaves 1.4-2 mm once the lifts are left out, which 1.5 mm took for flat)."""
    shape_gain: float = 0.5
    """[-] the part is curved when the quadric leaves at most this part of the plane's
    RMS residual: a real shape, not noise a quadric cannot explain either."""
    use_force: bool = True
    """Decide contact from force columns when the demonstration has them (fx, fy, fz in
    the world frame, or force / pressure); false uses the height band always."""
    force_contact_on: float = 2.0
    """[N] contact starts when the force along the normal moves this far from its
    baseline (a light wipe presses 5-20 N; sensor noise is a few tenths)."""
    force_contact_off: float = 1.0
    """[N] and ends when it falls below this (hysteresis: noise does not chatter)."""
    force_baseline_window: float = 0.2
    """[s] the sensor's level in the air (its offset, the tool's weight) is the moving
    average of the signal over this window where the same average of the tool's height
    is highest (noise averages out; the tool is off the surface at some point)."""
    estimate_level_percentile: float = 1.0
    """[%] percentile of heights taken as the contact level (robust to a few low outliers)."""
    estimate_refits: int = 2
    """[-] plane re-fits with re-selected contact samples: converges in one or two (at
    most 100, ``EXTRACTION_RANGES``)."""
    estimate_up_preference: float = 0.5
    """[-] a level plane's RANSAC score counts up to 1.5x a vertical one's (a table is
    likelier than a wall); a wall with several strokes still wins by its motion."""
    estimate_axis_weight: float = 0.5
    """[-] share of a sample's RANSAC score that asks its tool axis (the contact frame's
    z, the surface normal while the tool is applied: docs/formats.md) to agree with the
    plane's normal: a vertical plane through one scrubbed spot and its descents and
    lifts holds more motion than the table, but the tool was held upright. 0 ignores
    the orientations; at most 1."""
    estimate_ransac_iterations: int = 200
    """[-] planes drawn by RANSAC when estimating the surface: with half the motion on the
    surface, 200 draws miss it with probability (1 - 1/8)^200 < 1e-11. In [1, 10 000]
    (``EXTRACTION_RANGES``: each draw scores every candidate sample)."""

    def __post_init__(self) -> None:
        require_field_types(self)
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool):
                continue
            if not (math.isfinite(value) and value >= 0):
                raise InvalidInput(f"must be finite and >= 0, got {plain(value)}", field=f.name)
        for name in ("centreline_percentile", "estimate_level_percentile"):
            if getattr(self, name) > 100.0:
                raise InvalidInput(
                    f"must be a percentile in [0, 100], got {plain(getattr(self, name))}",
                    field=name,
                )
        for name in ("max_axis_angle", "max_drift_correction", "leg_max_angle"):
            if getattr(self, name) > math.pi / 2:
                raise InvalidInput(
                    f"must be an angle in [0, pi/2] [rad], got {plain(getattr(self, name))}",
                    field=name,
                )
        for name in (
            "slope_window",
            "min_samples",
            "lift_min_height",
            "lift_clear_height",
            "outlier_speed",
            "outlier_jump",
            "pause_speed",
            "contact_height",
            "contact_edge_window",
        ):
            if getattr(self, name) <= 0:
                raise InvalidInput(f"must be > 0, got {plain(getattr(self, name))}", field=name)
        for name in ("contact_edge_search", "contact_edge_min_speed", "pause_duration"):
            if not getattr(self, name) >= 0:
                raise InvalidInput(f"must be >= 0, got {plain(getattr(self, name))}", field=name)
        if not 0.0 < self.middle_fraction <= 1.0:
            raise InvalidInput(
                f"must be in (0, 1], got {self.middle_fraction}", field="middle_fraction"
            )
        if not 0.0 < self.leg_bend_window_fraction <= 1.0:
            raise InvalidInput(
                f"must be in (0, 1], got {self.leg_bend_window_fraction}",
                field="leg_bend_window_fraction",
            )
        for name in ("lift_relative_prominence", "estimate_axis_weight"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise InvalidInput(
                    f"must be in [0, 1], got {plain(getattr(self, name))}", field=name
                )
        for name, (lo, hi) in EXTRACTION_RANGES.items():  # bounded work and memory
            if not lo <= getattr(self, name) <= hi:
                raise InvalidInput(
                    f"must be in [{lo:g}, {hi:g}], got {plain(getattr(self, name))}", field=name
                )
        if self.force_contact_off > self.force_contact_on:
            raise InvalidInput(
                f"must be <= force_contact_on ({self.force_contact_on}), got "
                f"{self.force_contact_off}",
                field="force_contact_off",
            )
        if self.min_strokes < 2:
            raise InvalidInput(
                f"must be >= 2 (spacing needs two strokes), got {self.min_strokes}",
                field="min_strokes",
            )

    def to_dict(self) -> dict[str, Any]:
        """The parameters as a JSON-able mapping (floats rounded)."""
        return jsonable(dataclasses.asdict(self))


def jsonable(value: Any) -> Any:
    """Plain JSON types, floats rounded to JSON_DECIMALS (recursively)."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple | np.ndarray):
        return [jsonable(v) for v in value]
    if isinstance(value, bool | np.bool_):
        return bool(value)
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        return round(float(value), JSON_DECIMALS)
    return value
