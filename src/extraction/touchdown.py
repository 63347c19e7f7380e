"""Touch-down and lift-off instants from positions alone: the kink of the height.

A height band (``contact_height``) tells contact from air, but it is loose: a tool
descending onto the part is inside a 1 cm band some 0.1-0.2 s before it touches.
A pressed tool touches down still moving and is stopped by the part, so the height
above the surface has a kink there: it falls at a few cm/s, then follows the slow
pressing. Each band edge that borders a real stay in the air is moved to that kink,
found by a least-squares fit of a continuous hinge to the heights around it: a line
on each side a parabola, the two meeting at the kink time, which is free.
Lift-off is the same fit with time reversed. An edge whose best fit shows no clear
kink (the speed changes by less than ``contact_edge_min_speed``, as in a soft
landing at rest) keeps the band's edge.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .params import ExtractionParams
from .runs import true_runs

__all__ = ["EdgeFit", "refine_contact_ends"]

#: Kink times tried per sample interval in the fine pass [-].
FINE_STEPS = 4
#: Most kink times tried in the coarse pass [-] (a coarser step keeps high rates cheap).
COARSE_CANDIDATES = 80


@dataclass(frozen=True)
class EdgeFit:
    """One moved band edge: sample index before and after [-], kink time [s], and the
    change of the normal speed there [m/s] (air side minus contact side, > 0)."""

    kind: str  # "touch_down" or "lift_off"
    band_index: int
    index: int
    time: float
    speed_change: float

    def to_dict(self) -> dict:
        """JSON-able form (the pattern's ``diagnostics.contact_edges``)."""
        return {
            "kind": self.kind,
            "band_index": int(self.band_index),
            "index": int(self.index),
            "time": float(self.time),
            "speed_change": float(self.speed_change),
        }


def _hinge_fits(tt: np.ndarray, z: np.ndarray, taus: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares hinges through heights ``z`` [m] at times ``tt`` [s], one per kink
    time in ``taus`` [s] (K,): a line in contact (after the kink), a line plus a
    parabola in the air (before it), meeting at the kink. Returns the residual sums of
    squares [m^2] and the air side's slope minus the contact side's [m/s], each (K,)."""
    d = tt[None, :] - taus[:, None]
    air = np.minimum(d, 0.0)
    basis = np.stack([np.ones_like(d), d, air, air * air], axis=2)  # (K, n, 4)
    gram = np.einsum("kni,knj->kij", basis, basis)
    rhs = np.einsum("kni,n->ki", basis, z)
    coef = np.linalg.solve(gram + 1e-18 * np.eye(4), rhs[..., None])[..., 0]
    resid = z[None, :] - np.einsum("kni,ki->kn", basis, coef)
    return np.einsum("kn,kn->k", resid, resid), coef[:, 2]


def _touch_down(
    t: np.ndarray, z: np.ndarray, band: int, params: ExtractionParams
) -> tuple[float, float] | None:
    """Kink time [s] of heights ``z`` descending onto contact, looked for from the band's
    first contact sample ``band`` up to ``contact_edge_search`` later, and the speed
    change there [m/s] (the air side's fall onto the part, at least
    ``contact_edge_min_speed``); None with too few samples or no such kink.

    One sample set for every kink time tried (``contact_edge_window`` before the band's
    edge to ``contact_edge_search`` after it), so the residuals compare fairly; a coarse
    pass over at most :data:`COARSE_CANDIDATES` times, then a fine one around the best.
    """
    t0 = t[band]
    m = (t >= t0 - params.contact_edge_window) & (t <= t0 + params.contact_edge_search)
    tt, zz = t[m] - t0, z[m]
    if tt.size < 8:
        return None
    dt = float(np.median(np.diff(tt)))
    last = float(tt[-1]) - 3.0 * dt  # a few contact samples after the latest kink
    if last <= 0.0:
        return None
    step = max(dt / FINE_STEPS, last / COARSE_CANDIDATES)

    def best(taus: np.ndarray) -> tuple[float, float, float] | None:
        """(sse, speed change, kink time) of the best hinge that stops a descent."""
        taus = taus[(taus >= 0.0) & (taus <= last)]
        if taus.size == 0:
            return None
        sse, slope = _hinge_fits(tt, zz, taus)
        ok = np.flatnonzero(-slope >= min_speed)
        if ok.size == 0:
            return None
        k = ok[np.argmin(sse[ok])]
        return float(sse[k]), float(-slope[k]), float(taus[k])

    min_speed = params.contact_edge_min_speed
    coarse = best(np.arange(0.0, last, step))
    if coarse is None:
        return None
    fine = best(coarse[2] + np.arange(-FINE_STEPS, FINE_STEPS + 1) * (step / FINE_STEPS))
    _, change, tau = fine if fine is not None else coarse
    return t0 + tau, change


def _edge(
    t: np.ndarray, z: np.ndarray, band: int, inward: int, params: ExtractionParams
) -> tuple[int, float, float] | None:
    """The kink at the band edge ``band`` (first contact sample for a touch-down, for a
    lift-off the last one), searched ``contact_edge_search`` inward; None if unclear.
    Lift-off is solved as a touch-down in reversed time."""
    if inward < 0:  # lift-off: reverse time and index
        n = t.size
        found = _edge(-t[::-1], z[::-1], n - 1 - band, 1, params)
        if found is None:
            return None
        idx, tau, change = found
        return n - 1 - idx, -tau, change
    fit = _touch_down(t, z, band, params)
    if fit is None or fit[1] < params.contact_edge_min_speed:
        return None
    tau, change = fit
    return int(np.searchsorted(t, tau, side="left")), tau, change


def refine_contact_ends(
    t: np.ndarray, z: np.ndarray, contact: np.ndarray, params: ExtractionParams
) -> tuple[np.ndarray, tuple[EdgeFit, ...]]:
    """Contact mask with each touch-down and lift-off moved to the kink of the height.

    Args:
        t: sample times, shape (N,), strictly increasing [s].
        z: height above the training surface (or the fitted part), shape (N,) [m].
        contact: the height band's contact mask, shape (N,) bool.
        params: ``contact_edge_window``, ``contact_edge_search``,
            ``contact_edge_min_speed``; ``max_contact_gap`` (shorter gaps in the band
            are flicker inside contact, not a stay in the air).

    Returns:
        The refined mask (a copy; contact runs apart by at most ``max_contact_gap``
        count as one, whose first and last samples are the edges; edges move only
        inward, so contact only shrinks), and one :class:`EdgeFit` per moved edge.
    """
    out = np.asarray(contact, dtype=bool).copy()
    fits: list[EdgeFit] = []
    for a, b in _episodes(t, out, params.max_contact_gap):
        if a > 0:
            found = _edge(t, z, a, 1, params)
            if found is not None and a < found[0] < b:
                out[a : found[0]] = False
                fits.append(EdgeFit("touch_down", a, found[0], float(found[1]), float(found[2])))
                a = found[0]
        found = _edge(t, z, b - 1, -1, params)
        if found is not None and a <= found[0] < b - 1:
            out[found[0] + 1 : b] = False
            fits.append(EdgeFit("lift_off", b - 1, found[0], float(found[1]), float(found[2])))
    return out, tuple(fits)


def _episodes(t: np.ndarray, mask: np.ndarray, gap: float) -> list[tuple[int, int]]:
    """Half-open ranges of the True runs of ``mask``, runs apart by at most ``gap`` [s]
    merged (a noisy sample at the band's edge splits no contact)."""
    merged: list[tuple[int, int]] = []
    for a, b in true_runs(mask):
        if merged and t[a] - t[merged[-1][1] - 1] <= gap:
            merged[-1] = (merged[-1][0], b)
        else:
            merged.append((a, b))
    return merged
