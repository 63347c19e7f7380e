"""A local slow-down of a stroke piece's clock: smooth bumps in ``dt / dtau``.

The dense proof of a stroke piece (:mod:`.strokes`) finds where the jerk (or the
velocity, or the acceleration) exceeds its limit; slowing the whole piece by ``k`` fixes
that at the price of ``(1 / k - 1)`` of its duration. A clock warp slows it only there:
the motion ``P(s(tau))`` of the profile time ``tau`` is executed at the time

    t(tau) = integral_0^tau g(u) du,   g = 1 + sum_i b_i phi((u - c_i) / w) >= 1,

with ``phi(x) = (1 - x^2)^3`` on [-1, 1] (0 outside), bumps on a lattice ``c_i`` of
spacing ``WARP_STEP`` and half-width ``w = 2 WARP_STEP`` (a time sees four bumps): ``g``
is C2, so the executed jerk stays continuous. With ``k = dtau / dt = 1 / g``, the chain
rule gives::

    sd = s1 k,  sdd = s2 k^2 + s1 k',  sddd = s3 k^3 + 3 s2 k k' + s1 k''
    k' = -g1 / g^3,  k'' = -g2 / g^4 + 3 g1^2 / g^5       (derivatives in t; g1, g2 in tau)

(s1..s3: the profile's path velocity, acceleration and jerk at ``tau``). Where the warp
is 1 nothing changes; inside a bump velocities scale by about k, accelerations by k^2 and
jerks by k^3, plus the bump's own small ``k'`` and ``k''`` terms, which the proof checks
like every other term. Each bump costs ``b w 32 / 35`` seconds. The profile's ends stay
at rest with zero acceleration (``s1 = s2 = 0`` there), whatever the bumps.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import TimingInfeasible

WARP_STEP = 0.1
"""Spacing of the warp's bumps [s of profile time] (half-width twice that): a bump's own
``k''`` term is ``~ b / w^2`` of the path speed, so narrow bumps add jerk; 0.1 s (0.2 s
half-width) keeps that a few percent of the PR2's limits for a 5 % slow-down."""

BUMP_AREA = 32.0 / 35.0
"""Integral of the bump ``phi`` over [-1, 1] [-]."""

INVERSE_TOL = 1e-12
"""Newton's iterations for ``tau(t)`` stop when ``|t(tau) - t|`` is below this [s]."""

INVERSE_ITERATIONS = 60
"""At most this many Newton iterations (g >= 1 and smooth: a few suffice)."""


def _phi(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The bump and its first two derivatives at x (0 outside [-1, 1])."""
    xc = np.clip(x, -1.0, 1.0)  # at the clipped ends all three are 0
    return _phi_clipped(xc, xc * xc)


def _phi_clipped(xc: np.ndarray, sq: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`_phi` at x already clipped to [-1, 1] (``xc``, and ``sq = xc * xc``)."""
    one = 1.0 - sq
    one2 = one * one
    return one2 * one, -6.0 * xc * one2, one * (24.0 * sq - 6.0 * one)


def _rates(g: np.ndarray, g1: np.ndarray, g2: np.ndarray):
    """k = dtau/dt = 1 / g and its first two time derivatives from g and its tau
    derivatives (see the module docstring)."""
    return 1.0 / g, -g1 / g**3, -g2 / g**4 + 3.0 * g1**2 / g**5


def _area(x: np.ndarray) -> np.ndarray:
    """The bump's integral from -1 to x (0 before, 32/35 after)."""
    xc = np.clip(x, -1.0, 1.0)
    return _area_clipped(xc, xc * xc)


def _area_clipped(xc: np.ndarray, sq: np.ndarray) -> np.ndarray:
    """:func:`_area` at x already clipped to [-1, 1] (``xc``, and ``sq = xc * xc``)."""
    return xc * (1.0 - sq * (1.0 - sq * (0.6 - sq / 7.0))) + 16.0 / 35.0


_NEIGHBOURS = np.arange(-1, 3)
"""The four bumps j-1 .. j+2 that may cover a time in bin j, relative to j."""


def _sum4(terms: np.ndarray) -> np.ndarray:
    """The sum over the four bumps of terms (4, K), (K,): numpy's ``terms.T.sum(axis=1)``
    bit for bit (from 0.0, in order), without its slow reduction over a short axis."""
    return (((0.0 + terms[0]) + terms[1]) + terms[2]) + terms[3]


def _lattice_sum_min() -> float:
    """min over x of sum_m phi((x - m) / 2): bumps of half-width 2 at unit spacing."""
    x = np.linspace(0.0, 1.0, 1001)[:, None]
    m = np.arange(-3, 5)[None, :]
    return float(np.min(_phi((x - m) / 2.0)[0].sum(axis=1)))


LATTICE_SUM = _lattice_sum_min()
"""The bumps of a lattice (half-width twice the spacing) sum to at least this (~1.83)."""


@dataclass(frozen=True)
class ClockWarp:
    """Bumps in ``g = dt / dtau`` on a lattice (see the module docstring).

    Bump i is centred at ``c_i = (i - 2) * step`` [s of profile time] with half-width
    ``w = 2 * step`` and height ``heights[i] >= 0``; a time sees at most four bumps.

    Attributes:
        step: lattice spacing [s].
        heights: b_i (M,) [-], M covering the piece's profile time and 2 more each side.
    """

    step: float
    heights: np.ndarray

    @classmethod
    def identity(cls, duration: float = 0.0, step: float = 0.1) -> ClockWarp:
        """No slow-down (t = tau) on a lattice over [0, duration] [s]."""
        count = int(np.ceil(max(duration, 0.0) / step)) + 5
        return cls(float(step), np.zeros(count))

    @property
    def empty(self) -> bool:
        """Whether no bump is raised."""
        return not np.any(self.heights > 0.0)

    def _near(self, tau: np.ndarray):
        """Per time, the bin j (c_j <= tau < c_j + step) and the four bumps j-1 .. j+2
        that may cover it: indices (4, K), clipped, and whether each exists (None when all
        do: no index was clipped)."""
        j = np.floor(tau / self.step).astype(int) + 2
        idx = _NEIGHBOURS[:, None] + j[None, :]
        if j.size == 0 or (j.min() >= 1 and j.max() + 2 < self.heights.size):
            return j, idx, None
        ok = (idx >= 0) & (idx < self.heights.size)
        return j, np.clip(idx, 0, self.heights.size - 1), ok

    def g(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """g, dg/dtau, d2g/dtau2 at profile times tau (K,)."""
        tau = np.asarray(tau, dtype=float)
        if self.empty:
            return np.ones(tau.size), np.zeros(tau.size), np.zeros(tau.size)
        return self._g_of(self._local(tau))

    def _g_of(self, local) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`g` from :meth:`_local` of the times."""
        xc, sq, b, _ = local
        w = 2.0 * self.step
        phi, d1, d2 = _phi_clipped(xc, sq)
        return 1.0 + _sum4(phi * b), _sum4(d1 * b) / w, _sum4(d2 * b) / w**2

    def _local(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Per time, the four bumps that may cover it: the bump coordinate
        ``(tau - c_i) / w`` clipped to [-1, 1] (4, K) and its square, their heights (0
        where absent) (4, K), and the bin j (K,)."""
        j, idx, ok = self._near(tau)
        x = (tau[None, :] - (idx - 2) * self.step) / (2.0 * self.step)
        xc = np.clip(x, -1.0, 1.0)
        b = self.heights[idx] if ok is None else np.where(ok, self.heights[idx], 0.0)
        return xc, xc * xc, b, j

    def _integral(self, tau: np.ndarray, local=None) -> np.ndarray:
        """sum_i b_i w Phi((tau - c_i) / w) (Phi from -1: 0 before a bump, 32/35 after);
        ``local``: :meth:`_local` of ``tau`` when already computed."""
        xc, sq, b, j = self._local(tau) if local is None else local
        w = 2.0 * self.step
        full = np.concatenate([[0.0], np.cumsum(self.heights * w * BUMP_AREA)])
        done = full[np.clip(j - 1, 0, self.heights.size)]  # bumps 0 .. j-2 are complete
        return done + _sum4(_area_clipped(xc, sq) * b) * w

    def forward(self, tau: np.ndarray) -> np.ndarray:
        """t(tau) = integral_0^tau g [s] for profile times tau (K,)."""
        tau = np.asarray(tau, dtype=float)
        if self.empty:
            return tau.copy()
        return tau + self._integral(tau) - self._integral(np.zeros(1))[0]

    def _forward_and_g(self, tau: np.ndarray, origin: float, local=None):
        """(:meth:`forward`, :meth:`g`'s g) at tau (K,) from one bump lookup (the same
        values); ``origin`` is ``_integral`` at 0; ``local``: :meth:`_local` of ``tau``
        when already computed."""
        local = self._local(tau) if local is None else local
        _, sq, b, _ = local
        one = 1.0 - sq  # _phi's value only
        return tau + self._integral(tau, local) - origin, 1.0 + _sum4(one * one * one * b)

    def inverse(self, t: np.ndarray, segment: int = -1) -> np.ndarray:
        """tau(t) for times t (K,) (Newton's method; t(tau) is increasing, g >= 1).

        Raises:
            TimingInfeasible: no convergence (a bug: g >= 1 is smooth and bounded).
        """
        t = np.asarray(t, dtype=float)
        if self.empty:
            return t.copy()
        return self._newton(t, segment)[0]

    def inverse_and_rates(
        self, t: np.ndarray, segment: int = -1
    ) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """(:meth:`inverse` of t (K,) [s], :meth:`rates` there), the same values, with the
        bump lookup of Newton's last step shared by the rates."""
        t = np.asarray(t, dtype=float)
        if self.empty:
            tau = t.copy()
            return tau, self.rates(tau)
        tau, local = self._newton(t, segment)
        return tau, _rates(*self._g_of(local))

    def _newton(self, t: np.ndarray, segment: int):
        """:meth:`inverse` of a raised warp: (tau (K,), :meth:`_local` of tau)."""
        # start from a table of t(tau) (16 points per bump spacing), then Newton
        end = float(np.max(t, initial=0.0))
        table = np.linspace(0.0, end, int(np.ceil(end / self.step * 16.0)) + 2)
        tau = np.interp(t, self.forward(table), table)
        origin = float(self._integral(np.zeros(1))[0])
        for _ in range(INVERSE_ITERATIONS):
            local = self._local(tau)
            at, g = self._forward_and_g(tau, origin, local)
            err = at - t
            if np.max(np.abs(err), initial=0.0) <= INVERSE_TOL:
                return tau, local
            tau = tau - err / g
        raise TimingInfeasible(segment, "the stroke's clock warp did not invert")

    def rates(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """k = dtau/dt and its first two time derivatives at profile times tau (K,)."""
        return _rates(*self.g(tau))

    def edges(self) -> np.ndarray:
        """Profile times where a raised bump starts or ends [s]."""
        i = np.flatnonzero(self.heights > 0.0)
        c = (i - 2) * self.step
        return np.concatenate([c - 2.0 * self.step, c + 2.0 * self.step])

    def raised(self, tau: np.ndarray, need: np.ndarray, shrink: float) -> ClockWarp:
        """This warp with its bumps raised where the clock must slow.

        Args:
            tau: profile time of every proof sample (K,) [s].
            need: per sample, the factor its clock must slow by (K,) [-] (1: none).
            shrink: the re-timing's factor (< 1): the clock slows by ``need / shrink``.

        Each bump takes the largest need of the samples it covers and grows by
        ``g (need / shrink - 1) / LATTICE_SUM``, so that the lattice's sum raises g by at
        least that factor wherever a sample needed it.
        """
        over = need > 1.0
        if not np.any(over):
            return self
        m = self.heights.size
        j = np.clip(np.floor(tau[over] / self.step).astype(int) + 2, 0, m - 1)
        per_bin = np.ones(m)
        np.maximum.at(per_bin, j, need[over])
        g = np.ones(m)
        np.maximum.at(g, j, self.g(tau[over])[0])
        pad = np.concatenate([np.ones(2), per_bin, np.ones(2)])
        gpad = np.concatenate([np.ones(2), g, np.ones(2)])
        # bump i covers bins i-2 .. i+1
        cover = np.max([pad[o : o + m] for o in range(4)], axis=0)
        base = np.max([gpad[o : o + m] for o in range(4)], axis=0)
        grow = np.where(cover > 1.0, base * (cover / shrink - 1.0) / LATTICE_SUM, 0.0)
        return ClockWarp(self.step, self.heights + grow)


def slowdown_need(pd, pdd, pddd, vmax, amax, jmax, tolerance: float) -> np.ndarray:
    """Per proof sample, the factor its clock must slow by (K,) [-]: 1 where every ratio
    is within ``1 + tolerance``, else ``max(velocity ratio, sqrt(acceleration ratio),
    cbrt(jerk ratio))`` (velocities scale with the clock, accelerations with its square,
    jerks with its cube). Velocities, accelerations, jerks (K, d); limits (d,) or (K, d)."""
    rv, ra, rj = (_worst_ratio(x, lim) for x, lim in ((pd, vmax), (pdd, amax), (pddd, jmax)))
    tol = 1.0 + tolerance
    over = (rv > tol) | (ra > tol) | (rj > tol)
    return np.where(over, np.maximum.reduce([rv, np.sqrt(ra), np.cbrt(rj)]), 1.0)


def _worst_ratio(x: np.ndarray, lim: np.ndarray) -> np.ndarray:
    """Per sample, the largest ``|x| / lim`` over the columns of x (K, d) [-], limits (d,)
    or (K, d): ``nan_to_num(|x| / lim, nan=0).max(axis=1)`` (NaN counts as 0, inf as the
    largest float)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.abs(x) / np.broadcast_to(lim, x.shape)
    if not np.all(np.asarray(lim) > 0.0):  # negative ratios possible: numpy's own way
        return np.nan_to_num(r, nan=0.0).max(axis=1)
    # r >= 0 or NaN: a running fmax from 0 drops the NaNs; column by column, as numpy's
    # reduction over a short axis costs ten times more
    worst = np.zeros(r.shape[0])
    for j in range(r.shape[1]):
        np.fmax(worst, r[:, j], out=worst)
    return np.nan_to_num(worst)
