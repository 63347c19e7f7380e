"""The fast exact cover search visits the same nodes as the one it replaced: the
previous search, kept here verbatim as the reference, and :func:`exact_cover` return the
same covers and completeness on structured instances (discs of reach on a grid, as base
poses reach a table), with the node limit cutting the search short and not."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner.reach.cover import _bits, exact_cover, greedy_cover

#: Node limits tried: one that cuts most searches short, one that lets most finish.
NODE_LIMITS = (300, 20_000)


def reference_exact_cover(
    masks: list[int], target: int, size: int, node_limit: int, max_covers: int
) -> tuple[list[tuple[int, ...]], bool]:
    """The exact cover search before the fast one (verbatim): covers of ``target`` with
    ``size`` of ``masks``.

    Returns:
        (covers found, at most ``max_covers``; True when the search was complete).
    """
    best_count = max((m.bit_count() for m in masks), default=0)
    by_point: dict[int, list[int]] = {}
    found: list[tuple[int, ...]] = []
    nodes = 0

    def covering(bit: int) -> list[int]:
        if bit not in by_point:
            by_point[bit] = [i for i, m in enumerate(masks) if m >> bit & 1]
        return by_point[bit]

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
        bit = min(bits, key=lambda b: len(covering(b)))
        options = sorted(covering(bit), key=lambda i: -(masks[i] & todo).bit_count())
        for i in options:
            if i in chosen:
                continue
            if not search(todo & ~masks[i], (*chosen, i)):
                return False
        return True

    complete = search(target, ())
    return sorted(set(found)), complete


def _instance(seed: int) -> tuple[np.ndarray, np.ndarray]:
    """(reach, shape (C, N); margin) of discs on a 30 x 20 grid (C = 30)."""
    rng = np.random.default_rng(seed)
    gx, gy = np.meshgrid(np.arange(30), np.arange(20))
    pts = np.column_stack([gx.ravel(), gy.ravel()]).astype(float)
    centres = rng.uniform([0, 0], [30, 20], (30, 2))
    radii = rng.uniform(4.0, 9.0, 30)
    reach = np.linalg.norm(pts[None] - centres[:, None], axis=2) <= radii[:, None]
    return reach, np.where(reach, rng.random(reach.shape), 0.0)


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("node_limit", NODE_LIMITS)
def test_same_covers_as_reference(seed, node_limit):
    reach, margin = _instance(seed)
    masks = [_bits(r) for r in reach]
    target = _bits(reach.any(axis=0))
    lower = max(1, math.ceil(int(reach.any(axis=0).sum()) / int(reach.sum(axis=1).max())))
    greedy = len(greedy_cover(reach, margin))
    outcomes = set()
    for size in range(lower, greedy + 1):
        got = exact_cover(masks, target, size, node_limit, 50)
        assert got == reference_exact_cover(masks, target, size, node_limit, 50)
        outcomes.add((bool(got[0]), got[1]))
    assert len(outcomes) > 1  # sizes with and without covers (or cut short)
