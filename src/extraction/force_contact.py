"""Contact from force, when the demonstration records it.

A force sensor says directly when the tool presses on the surface; position alone
cannot tell a light hover from contact. The columns used (``Demonstration.extras``):

* ``fx, fy, fz``: the force in the world frame [N]; the signal is its component along
  the surface normal, ``F . n``;
* otherwise a ``force`` or ``pressure`` column [N or any unit].

The signal's level in the air (its *baseline*: a sensor's offset, a tool's weight) is
its ``force_baseline_window`` moving average where the same moving average of the
tool's height above the surface is highest: wherever else the tool is, there it is in
the air. Contact is decided with hysteresis on the distance from that level, ``|signal -
baseline|`` (either sign convention of the sensor, and an offset of either sign, larger
than the pressing force or not): it starts when that distance reaches
``force_contact_on`` and ends when it falls below ``force_contact_off``. Touch-down
transients are short spikes above the threshold and change nothing.

Notation: t [s], forces [N], n the outward unit normal in the world frame.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .params import ExtractionParams
from .reversals import moving_average

#: Column sets recognized, in order of preference: world-frame vector, then a scalar.
FORCE_VECTOR = ("fx", "fy", "fz")
FORCE_SCALARS = ("force", "pressure")


@dataclass(frozen=True)
class ForceContact:
    """Contact decided by force, and the evidence.

    Attributes:
        signal: the columns used (``"fx,fy,fz"``, ``"force"`` or ``"pressure"``).
        contact: per sample, pressing, shape (N,) bool.
        baseline: the signal's level in the air [N] (measured at ``baseline_time``).
        on, off: the hysteresis thresholds above the baseline [N].
        peak: the largest signal above the baseline [N].
    """

    signal: str
    contact: np.ndarray
    baseline: float
    on: float
    off: float
    peak: float
    baseline_time: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        """JSON-able evidence."""
        return {
            "signal": self.signal,
            "baseline": round(self.baseline, 6),
            "baseline_time": round(self.baseline_time, 6),
            "on": self.on,
            "off": self.off,
            "peak": round(self.peak, 6),
            "contact_samples": int(np.count_nonzero(self.contact)),
        }


def force_signal(
    extras: dict[str, np.ndarray], normal: np.ndarray
) -> tuple[np.ndarray, str] | None:
    """The force along the normal (signed) from the demonstration's extra columns, and
    the columns' names, or None."""
    names = {k.lower(): k for k in extras}
    if all(c in names for c in FORCE_VECTOR):
        f = np.column_stack([np.asarray(extras[names[c]], dtype=float) for c in FORCE_VECTOR])
        return f @ np.asarray(normal, dtype=float), ",".join(FORCE_VECTOR)
    for c in FORCE_SCALARS:
        if c in names:
            return np.asarray(extras[names[c]], dtype=float), c
    return None


def hysteresis(x: np.ndarray, on: float, off: float) -> np.ndarray:
    """True from where x reaches ``on`` until it falls below ``off`` (off <= on)."""
    out = np.zeros(len(x), dtype=bool)
    state = False
    for i, v in enumerate(x):  # a two-state machine: a loop is the clearest form
        state = v >= off if state else v >= on
        out[i] = state
    return out


def air_level(
    t: np.ndarray, signal: np.ndarray, height: np.ndarray, window: float
) -> tuple[float, int]:
    """The signal's ``window`` [s] moving average where the tool's height's moving
    average is highest (the tool is in the air there), and that sample's index."""
    i = int(np.argmax(moving_average(t, height, window)))
    return float(moving_average(t, signal, window)[i]), i


def force_contact(
    t: np.ndarray,
    extras: dict[str, np.ndarray],
    normal: np.ndarray,
    height: np.ndarray,
    params: ExtractionParams,
) -> ForceContact | None:
    """Contact decided by force (see the module docstring), or None without force columns.

    Args:
        t: sample times, shape (N,) [s].
        extras: the demonstration's extra columns.
        normal: the surface's outward unit normal in the world frame, shape (3,).
        height: the tool's height above the surface, shape (N,) [m] (where it is
            highest, the signal's level is the air's).
        params: use_force, force_* fields.
    """
    found = force_signal(extras, normal)
    if found is None or not params.use_force:
        return None
    signal, name = found
    if not np.all(np.isfinite(signal)):
        return None
    t = np.asarray(t, dtype=float)
    baseline, i = air_level(
        t, signal, np.asarray(height, dtype=float), params.force_baseline_window
    )
    away = np.abs(signal - baseline)
    contact = hysteresis(away, params.force_contact_on, params.force_contact_off)
    return ForceContact(
        name,
        contact,
        baseline,
        params.force_contact_on,
        params.force_contact_off,
        float(away.max()),
        float(t[i]),
    )
