"""Timeline of a simulated demonstration: rest, then per stroke entry, contact, exit, transfer.

A demonstration is a contiguous list of :class:`Phase`; each maps absolute times
[s] to nominal (a, r, z) positions [m] in the training-surface frame. Moves in the
air are minimum-jerk motions, rest to rest in the plane; a descent is aimed
``touchdown_depth`` below the surface and cut where it meets it, and a rise starts
from there (the tool touches down and lifts off moving); contact strokes follow their path by
arc length with a ramped speed profile, time-warped by the hand's speed
fluctuation.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .params import SimParams

__all__ = ["Phase", "evaluate", "minjerk", "timeline"]


@dataclass(frozen=True)
class Phase:
    """One piece of the timeline: times [t0, t1) [s], contact or air, stroke index or -1."""

    t0: float
    t1: float
    contact: bool
    stroke: int
    fn: Callable[[np.ndarray], np.ndarray]  # absolute times (k,) -> (a, r, z) rows (k, 3)


def minjerk(x: np.ndarray) -> np.ndarray:
    """Quintic smoothstep on [0, 1] with zero velocity and acceleration at both ends."""
    x = np.clip(x, 0.0, 1.0)
    return x**3 * (10.0 - 15.0 * x + 6.0 * x**2)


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


def _move(t0: float, dur: float, p0, p1, arc: float = 0.0) -> Callable[[np.ndarray], np.ndarray]:
    """Rest-to-rest straight motion from p0 to p1 (a, r, z) [m], z raised by ``arc`` mid-way."""
    p0, p1 = np.asarray(p0, dtype=float), np.asarray(p1, dtype=float)

    def fn(t: np.ndarray) -> np.ndarray:
        x = minjerk((t - t0) / dur)
        out = p0 + np.outer(x, p1 - p0)
        out[:, 2] += arc * np.sin(math.pi * x)
        return out

    return fn


def _minjerk_inverse(y: float) -> float:
    """x in [0, 1] with minjerk(x) = y (bisection; minjerk is increasing on [0, 1])."""
    lo, hi = 0.0, 1.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if minjerk(np.array(mid)) < y else (lo, mid)
    return 0.5 * (lo + hi)


def _vertical(t0: float, dur: float, p0, p1, depth: float, down: bool) -> Callable:
    """A move from p0 to p1 (a, r, z) [m] whose height is a minimum-jerk move aimed
    ``depth`` below the surface (descent, ``down``) or started from there (rise), cut
    where it meets z = 0: the tool touches down or lifts off moving (in-plane, the move
    is rest-to-rest)."""
    p0, p1 = np.asarray(p0, dtype=float), np.asarray(p1, dtype=float)
    h = p0[2] if down else p1[2]
    if depth <= 0.0 or h <= 0.0:
        return _move(t0, dur, p0, p1)
    cut = _minjerk_inverse(h / (h + depth) if down else depth / (h + depth))

    def fn(t: np.ndarray) -> np.ndarray:
        x = np.clip((t - t0) / dur, 0.0, 1.0)
        out = p0 + np.outer(minjerk(x), p1 - p0)
        if down:
            out[:, 2] = h - (h + depth) * minjerk(cut * x)
        else:
            out[:, 2] = (h + depth) * minjerk(cut + (1.0 - cut) * x) - depth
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


def timeline(strokes, speeds, heights, rng, p: SimParams, contact_turns=None) -> list[Phase]:
    """Rest, then per stroke entry / contact / exit / transfer, then rest (contiguous).

    ``contact_turns[i]`` True keeps the tool on the surface from stroke i to stroke i + 1
    (no exit, transfer and entry: a contact move at ``turn_speed``; contact, stroke -1).
    """
    turns = [False] * len(strokes) if contact_turns is None else list(contact_turns)
    k = p.tremor_components
    fw = rng.uniform(*p.tremor_frequency, k)
    fw_phase = rng.uniform(0.0, 2 * math.pi, k)
    fw_w = rng.dirichlet(np.ones(k)) * p.speed_fluctuation / (2 * math.pi * fw)

    def delta(t: np.ndarray) -> np.ndarray:
        """Time warp of the strokes [s]; |d delta / dt| <= speed_fluctuation."""
        return np.sin(np.multiply.outer(t, 2 * math.pi * fw) + fw_phase) @ fw_w

    def jit(base: float) -> float:
        return base * (1.0 + rng.uniform(-p.timing_jitter, p.timing_jitter))

    phases: list[Phase] = []
    t = 0.0

    def add(dur: float, contact: bool, stroke: int, fn) -> None:
        nonlocal t
        phases.append(Phase(t, t + dur, contact, stroke, fn))
        t += dur

    run = p.entry_run
    d0, path0 = strokes[0]
    hover = np.array([*(path0[1:, 0] - run * d0), heights[0]])
    dur = jit(p.rest_duration)
    add(dur, False, -1, _move(t, dur, hover, hover))
    for i, (d, path) in enumerate(strokes):
        begin, end = path[1:, 0], path[1:, -1]
        above = np.array([*(begin - run * d), heights[i]])
        if i == 0 or not turns[i - 1]:
            dur = jit(p.entry_duration)
            add(dur, False, -1, _vertical(t, dur, above, [*begin, 0.0], p.touchdown_depth, True))
        dur, s_of = _speed_profile(float(path[0, -1]), float(speeds[i]), p.ramp_duration)
        add(dur, True, i, _contact(t, dur, s_of, path, delta))
        if i + 1 < len(strokes) and turns[i]:
            nxt = strokes[i + 1][1][1:, 0]
            dist = float(np.hypot(*(nxt - end)))
            dur = jit(max(p.min_turn_duration, dist / p.turn_speed))
            add(dur, True, -1, _move(t, dur, [*end, 0.0], [*nxt, 0.0]))
            continue
        lifted = np.array([*(end + run * d), heights[i + 1]])
        dur = jit(p.exit_duration)
        add(dur, False, -1, _vertical(t, dur, [*end, 0.0], lifted, p.touchdown_depth, False))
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


def evaluate(phases: list[Phase], times: np.ndarray):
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
