"""Validate demonstration samples: count, finite values, time, quaternions and units.

Shared by the CSV and bag readers. Each check raises
:class:`~extraction.errors.InvalidInput` naming the file, the row and the field:
too few samples, a non-finite value, time not strictly increasing or not plausibly
in seconds, a quaternion not of unit norm, positions that look like millimetres or
a far frame. Accepted quaternions are rescaled to unit norm.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from .demonstration import DEMO_COLUMNS, Demonstration
from .errors import InvalidInput
from .params import LoadParams

__all__ = ["checked_demonstration", "plural", "printable"]

#: Time-unit names tried, with their size in seconds, to explain implausible timestamps.
_TIME_UNITS = (("milliseconds", 1e-3), ("microseconds", 1e-6), ("nanoseconds", 1e-9))
#: The time step a recording most likely has [s] (100 Hz): the time unit guessed for
#: timestamps that are not seconds is the largest giving a step in LIKELY_STEPS, else
#: the one whose step is nearest this in ratio.
LIKELY_STEP = 0.01
#: Time steps of the usual recording rates [s]: 20 kHz to 20 Hz.
LIKELY_STEPS = (5e-5, 0.05)


def plural(n: int, noun: str) -> str:
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


def printable(text: str) -> str:
    """``text`` with control characters and line breaks escaped, for one-line messages."""
    return text if text.isprintable() else repr(text)[1:-1]


def checked_demonstration(
    samples: np.ndarray,
    extras: dict[str, np.ndarray],
    *,
    source: str,
    row_of: Callable[[int], int],
    fields: Sequence[str],
    params: LoadParams,
    quaternion_field: str = "qx,qy,qz,qw",
) -> Demonstration:
    """Validate samples and build the Demonstration.

    Args:
        samples: rows ``t, x, y, z, qx, qy, qz, qw``, shape (N, 8) [s, m, -].
        extras: other columns, each shape (N,).
        source: the file, for messages.
        row_of: sample index -> row number reported to the user.
        fields: the user's names of the 8 columns, for messages.
        params: plausibility thresholds.
        quaternion_field: the user's name of the quaternion, for messages.
    """
    with np.errstate(over="ignore", invalid="ignore"):  # huge values are reported, not warned
        return _checked(samples, extras, source, row_of, fields, params, quaternion_field)


def _checked(
    samples: np.ndarray,
    extras: dict[str, np.ndarray],
    source: str,
    row_of: Callable[[int], int],
    fields: Sequence[str],
    params: LoadParams,
    quaternion_field: str,
) -> Demonstration:
    n = samples.shape[0]
    if n < params.min_samples:
        raise InvalidInput(
            f"{plural(n, 'sample')}; a demonstration needs at least {params.min_samples}",
            source=source,
            row=row_of(n - 1) if n else None,
            field=fields[0],
        )

    def fail(message: str, i: int, field: str) -> InvalidInput:
        return InvalidInput(message, source=source, row=row_of(int(i)), field=field)

    for cols, names in ((samples, fields), *((v[:, None], (k,)) for k, v in extras.items())):
        bad = ~np.isfinite(cols)
        if bad.any():
            i, k = np.unravel_index(int(np.argmax(bad)), bad.shape)
            raise fail(f"{cols[i, k]} is not a finite number", i, names[k])

    t, p, q = samples[:, 0], samples[:, 1:4], samples[:, 4:8]
    dt = np.diff(t)
    if (dt <= 0).any():
        i = int(np.argmax(dt <= 0)) + 1
        how = "repeats" if dt[i - 1] == 0 else "is before"
        raise fail(
            f"time {t[i]:.9g} {how} the previous sample's {t[i - 1]:.9g}; "
            "timestamps must be strictly increasing",
            i,
            fields[0],
        )
    _check_time_units(t, dt, fail, fields[0], params)

    norm = np.linalg.norm(q, axis=1)
    off = np.abs(norm - 1.0)
    if (off > params.quaternion_norm_tolerance).any():
        i = int(np.argmax(off > params.quaternion_norm_tolerance))
        raise fail(
            f"quaternion norm {norm[i]:.6g} is not 1 (tolerance "
            f"{params.quaternion_norm_tolerance:g}); give unit quaternions (x, y, z, w)",
            i,
            quaternion_field,
        )

    a = np.abs(p)
    if a.max() > params.max_plausible_coordinate:
        i, k = np.unravel_index(int(np.argmax(a)), a.shape)
        raise fail(
            f"positions look like millimetres or centimetres, or a frame far from the robot "
            f"(max |{DEMO_COLUMNS[1 + k]}| = {a[i, k]:.6g}, over "
            f"{params.max_plausible_coordinate:g} m); give metres in the robot base frame",
            i,
            fields[1 + k],
        )
    extent = p.max(axis=0) - p.min(axis=0)
    if extent.max() > params.max_plausible_extent:
        k = int(np.argmax(extent))
        i = int(np.argmax(p[:, k]))
        raise fail(
            f"positions look like millimetres or centimetres ({DEMO_COLUMNS[1 + k]} spans "
            f"{extent[k]:.6g}, over {params.max_plausible_extent:g} m); give metres",
            i,
            fields[1 + k],
        )

    frozen_extras = {}
    for name, column in extras.items():
        column = np.array(column, dtype=float)
        column.setflags(write=False)
        frozen_extras[name] = column
    return Demonstration(
        t=t.copy(),
        position=p.copy(),
        orientation=q / norm[:, None],
        source=source,
        extras=frozen_extras,
    )


def _check_time_units(
    t: np.ndarray,
    dt: np.ndarray,
    fail: Callable[[str, int, str], InvalidInput],
    field: str,
    params: LoadParams,
) -> None:
    """Raise when the timestamps are not plausibly seconds (median step, duration)."""
    step = float(np.median(dt))
    duration = float(t[-1] - t[0])
    if step > params.max_plausible_sample_interval:
        reason = f"median time step {step:.6g} is over {params.max_plausible_sample_interval:g} s"
    elif duration > params.max_plausible_duration:
        reason = f"duration {duration:.6g} is over {params.max_plausible_duration:g} s"
    else:
        return
    # the largest unit giving a usual rate (LIKELY_STEPS), else the one whose step is
    # nearest LIKELY_STEP in ratio
    fits = [(n, s) for n, s in _TIME_UNITS if step * s <= params.max_plausible_sample_interval]
    usual = [(n, s) for n, s in fits if LIKELY_STEPS[0] <= step * s <= LIKELY_STEPS[1]]
    if fits:
        name, size = (
            usual or sorted(fits, key=lambda f: abs(math.log(step * f[1] / LIKELY_STEP)))
        )[0]
        unit = f"{name} (then sampled at {1.0 / (step * size):.4g} Hz)"
    else:
        unit = "a unit smaller than nanoseconds"
    row = len(t) - 1 if step <= params.max_plausible_sample_interval else 1
    raise fail(f"{reason}: timestamps look like {unit}; give seconds", row, field)
