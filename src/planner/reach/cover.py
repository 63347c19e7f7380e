"""Set cover of the surface's points by candidate base poses: greedy, then exact search.

Notation: C candidates, N points; ``reach`` (C, N) bool, ``margin`` (C, N) [rad] (0 where
unreachable). Masks are held as Python integers (bit k: point k), so union, difference
and popcount are single operations on any N.

:func:`cover` runs greedy set cover (most newly covered points, ties to more summed
margin, then lower index), then :func:`exact_cover` for every size from the lower bound
``ceil(coverable / best single)`` up to the greedy size less one: a depth-first search
that branches on the uncovered point with the fewest covering candidates (each of them in
order of new points), prunes a branch when its uncovered points exceed the remaining
slots times the best single candidate's count, and stops after ``node_limit`` nodes.
Candidates whose mask is a strict subset of another's are dropped first (dominated;
of equal masks the one with the most margin stays), and only the ``top`` candidates by count take part. Among the covers of the
smallest size found, the one with the most margin (sum over points of the best chosen
candidate's margin) wins.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class CoverParams:
    """Settings of the cover search.

    Attributes:
        top: candidates (by reachable count, after dominance) the exact search uses.
            40: the best poses of a table's edges; lesser ones rarely belong to a
            smallest cover.
        node_limit: largest number of search nodes per size tried. 200000: about 1 s.
        max_covers: covers of the smallest size collected before the margin tie-break.
    """

    top: int = 40
    node_limit: int = 200_000
    max_covers: int = 50


def _bits(row: np.ndarray) -> int:
    """A boolean row, shape (N,), as an integer (bit k: row[k])."""
    packed = np.packbits(np.asarray(row, dtype=bool), bitorder="little")
    return int.from_bytes(packed.tobytes(), "little")


def _score(reach: np.ndarray, margin: np.ndarray, sel: tuple[int, ...]) -> float:
    """Sum over covered points of the best selected candidate's margin [rad]."""
    rows = list(sel)
    return float(np.max(np.where(reach[rows], margin[rows], 0.0), axis=0).sum())


def greedy_cover(reach: np.ndarray, margin: np.ndarray) -> list[int]:
    """Greedy set cover of every point some candidate reaches (indices, in pick order)."""
    todo = reach.any(axis=0)
    out: list[int] = []
    while todo.any():
        hit = reach & todo
        gain = hit.sum(axis=1)
        gm = np.where(hit, margin, 0.0).sum(axis=1)
        best = max(range(len(gain)), key=lambda c: (int(gain[c]), float(gm[c]), -c))
        out.append(best)
        todo &= ~reach[best]
    return out


def undominated(reach: np.ndarray, margin: np.ndarray) -> list[int]:
    """Candidates whose mask is no strict subset of another's (of equal masks, the one
    with the most summed margin, then the lowest index, stays); empty masks are dropped."""
    masks = [_bits(r) for r in reach]
    score = np.where(reach, margin, 0.0).sum(axis=1)
    keep = []
    for a, ma in enumerate(masks):
        if ma == 0:
            continue
        beaten = any(
            b != a and not ma & ~mb and (mb != ma or (float(score[b]), -b) > (float(score[a]), -a))
            for b, mb in enumerate(masks)
        )
        if not beaten:
            keep.append(a)
    return keep


def _cover_counts(masks: list[int], target: int) -> list[int]:
    """How many of ``masks`` cover each point (bit) of ``target``, a list indexed by bit."""
    width = max([target.bit_length(), *(m.bit_length() for m in masks)]) or 1
    nbytes = (width + 7) // 8
    rows = [np.frombuffer(m.to_bytes(nbytes, "little"), dtype=np.uint8) for m in masks]
    if not rows:
        return [0] * width
    bits = np.unpackbits(np.stack(rows), axis=1, bitorder="little")
    return bits.sum(axis=0, dtype=np.int64).tolist()


def exact_cover(
    masks: list[int], target: int, size: int, node_limit: int, max_covers: int
) -> tuple[list[tuple[int, ...]], bool]:
    """Covers of ``target`` with ``size`` of ``masks`` (positions in ``masks``).

    Returns:
        (covers found, at most ``max_covers``; True when the search was complete).
    """
    masks, target = [int(m) for m in masks], int(target)
    best_count = max((m.bit_count() for m in masks), default=0)
    ncover = _cover_counts(masks, target)
    by_point: dict[int, list[int]] = {}
    found: list[tuple[int, ...]] = []
    nodes = 0
    count_of = ncover.__getitem__

    def search(todo: int, chosen: tuple[int, ...]) -> bool:
        nonlocal nodes
        nodes += 1
        if nodes > node_limit or len(found) >= max_covers:
            return False
        if todo == 0:
            found.append(tuple(sorted(chosen)))
            return True
        left = size - len(chosen)
        if left == 0 or todo.bit_count() > left * best_count:
            return True
        # branch on the uncovered point with the fewest covering candidates (of a sample)
        bits = []
        rest = todo
        while rest and len(bits) < 16:
            low = rest & -rest
            bits.append(low.bit_length() - 1)
            rest ^= low
        bit = min(bits, key=count_of)
        cov = by_point.get(bit)
        if cov is None:
            cov = by_point[bit] = [i for i, m in enumerate(masks) if m >> bit & 1]
        gain = {i: -(masks[i] & todo).bit_count() for i in cov}
        for i in sorted(cov, key=gain.__getitem__):
            if i in chosen:
                continue
            if not search(todo & ~masks[i], (*chosen, i)):
                return False
        return True

    complete = search(target, ())
    return sorted(set(found)), complete


def cover(reach: np.ndarray, margin: np.ndarray, params: CoverParams = CoverParams()) -> list[int]:
    """Indices of the chosen candidates, sorted (see the module doc).

    Args:
        reach: reachable mask per candidate and point, shape (C, N).
        margin: joint-limit margin per candidate and point [rad], 0 where unreachable.
    """
    reach = np.asarray(reach, dtype=bool)
    margin = np.nan_to_num(np.asarray(margin, dtype=float), nan=0.0)
    greedy = greedy_cover(reach, margin)
    if len(greedy) <= 1:
        return sorted(greedy)
    target_row = reach.any(axis=0)
    keep = undominated(reach, margin)
    keep.sort(key=lambda c: (-int(reach[c].sum()), c))
    pool = keep[: params.top]
    masks = [_bits(reach[c]) for c in pool]
    target = _bits(target_row)
    union = 0
    for m in masks:
        union |= m
    if union != target:
        return sorted(greedy)
    best_single = int(reach.sum(axis=1).max())
    lower = max(1, math.ceil(int(target_row.sum()) / best_single))
    for size in range(lower, len(greedy)):
        found, _ = exact_cover(masks, target, size, params.node_limit, params.max_covers)
        if found:
            sel = [tuple(pool[i] for i in f) for f in found]
            best = max(sel, key=lambda s: (_score(reach, margin, s), [-i for i in sorted(s)]))
            return sorted(best)
    return sorted(greedy)
