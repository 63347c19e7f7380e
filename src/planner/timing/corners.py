"""Where a stroke must be cut: merged duplicates, corners, cusps and abrupt reversals.

A stroke's joint path is timed piece by piece, each piece from rest to rest
(:mod:`.strokes`); the pieces end where the joint-space chords turn too sharply for a
spline through the waypoints to follow without overshooting.
"""

from __future__ import annotations

import numpy as np


def distinct_waypoints(q: np.ndarray, tol: float) -> np.ndarray:
    """Indices of waypoints (N, n) kept after merging runs closer than ``tol`` (max-abs) [rad].

    The first and last waypoints are always kept.

    A waypoint is compared with the last one kept. When every consecutive step is either
    an exact repeat (0) or longer than ``tol``, that comparison equals the comparison
    with the previous waypoint (a repeat of a kept waypoint is that waypoint), so the
    steps decide at once; only a path with a step in (0, tol] is walked one by one.
    """
    step = np.max(np.abs(np.diff(q, axis=0)), axis=1) if q.shape[0] > 1 else np.zeros(0)
    if not np.any((step > 0.0) & (step <= tol)):
        keep_mask = np.concatenate([[True], step > tol])
        if not keep_mask[-1]:
            # the last waypoint replaces the last kept one (or is appended to the first)
            last = np.flatnonzero(keep_mask)[-1]
            if last > 0:
                keep_mask[last] = False
            keep_mask[-1] = True
        return np.flatnonzero(keep_mask).astype(int)
    return _distinct_walk(q, tol)


def _distinct_walk(q: np.ndarray, tol: float) -> np.ndarray:
    """:func:`distinct_waypoints` one waypoint at a time."""
    keep = [0]
    for i in range(1, q.shape[0]):
        if np.max(np.abs(q[i] - q[keep[-1]])) > tol:
            keep.append(i)
    if keep[-1] != q.shape[0] - 1:
        if len(keep) > 1:
            keep[-1] = q.shape[0] - 1
        else:
            keep.append(q.shape[0] - 1)
    return np.asarray(keep, dtype=int)


def _abrupt_reversal(a: np.ndarray, b: np.ndarray, fraction: float) -> np.ndarray:
    """Per chord pair: some joint reverses with both of its steps >= fraction x the chords.

    A joint that reverses smoothly (a loop's turning point) slows through zero, so its
    steps on either side are small; at a cusp or a zigzag's tip it reverses at speed,
    which a spline through the waypoints can only follow by overshooting.
    """
    scale = np.maximum(np.linalg.norm(a, axis=1), np.linalg.norm(b, axis=1))[:, None]
    fast = np.minimum(np.abs(a), np.abs(b)) >= fraction * scale
    return np.any((a * b < 0.0) & fast, axis=1)


def corner_indices(
    q: np.ndarray, angle: float, reversal_fraction: float = 0.0, cusp_angle: float = np.pi
) -> np.ndarray:
    """Interior waypoints of ``q`` (m, n) where a stroke must be cut and come to rest.

    A waypoint is a corner when the joint-space chord turns there by more than ``angle``
    [rad] and some joint reverses abruptly (see :func:`_abrupt_reversal`; with
    ``reversal_fraction`` 0 every turn over ``angle`` counts), or when it turns by more
    than ``cusp_angle`` [rad] whatever the joints do.
    """
    d = np.diff(q, axis=0)
    if d.shape[0] < 2:
        return np.zeros(0, dtype=int)
    nrm = np.linalg.norm(d, axis=1)
    turn = np.arccos(np.clip(np.sum(d[:-1] * d[1:], axis=1) / (nrm[:-1] * nrm[1:]), -1.0, 1.0))
    abrupt = _abrupt_reversal(d[:-1], d[1:], reversal_fraction) if reversal_fraction > 0 else True
    cut = ((turn > angle) & abrupt) | (turn > cusp_angle)
    if d.shape[0] >= 3:
        # a cusp whose tip falls between two waypoints turns in two steps, each of which
        # may stay under the threshold: compare the chords on either side of the middle
        # one against twice the threshold (what two steps at the threshold turn; a
        # smooth bend turns less), and cut at both ends of the middle chord (the spline
        # would overshoot through either)
        turn2 = np.arccos(np.clip(np.sum(d[:-2] * d[2:], axis=1) / (nrm[:-2] * nrm[2:]), -1.0, 1.0))
        abrupt2 = (
            _abrupt_reversal(d[:-2], d[2:], reversal_fraction) if reversal_fraction > 0 else True
        )
        sharp2 = ((turn2 > min(2.0 * angle, np.pi - 1e-9)) & abrupt2) | (turn2 > cusp_angle)
        split = np.flatnonzero(sharp2 & ~cut[:-1] & ~cut[1:])
        cut[split] = True
        cut[split + 1] = True
    return 1 + np.flatnonzero(cut)
