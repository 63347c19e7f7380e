"""Split a tiled surface path into patches, one per base pose.

Notation: B base poses; a reach mask per base over the points of one surface grid
(:func:`~planner.reach.grid.surface_grid`), shape (B, N); a path waypoint is reachable from
a base when the grid cell it falls in (the nearest cell centre) is reachable from it.

Masks are *eroded* before use (:func:`eroded`): a cell counts only when its neighbours
within ``erosion`` cells are reachable too, so a waypoint between cell centres is not
sent to a base that reaches the centre but not the waypoint. A waypoint no eroded mask
reaches falls back to the raw masks; one no raw mask reaches is *unreached*: it is left
out of every patch and reported.

Assignment, per stroke (the contact run of one tiled stroke):

* whole: the stroke goes to the base that reaches all of its waypoints, the one with the
  most joint-limit margin (mean over the stroke's cells) among several;
* split: otherwise the stroke is cut into pieces, walking from its start: each piece is
  the longest run of waypoints one base reaches from the current waypoint; the next piece
  starts up to ``stroke_overlap`` [m] (arc length along the stroke) *before* the previous
  piece ended, as far back as its base reaches, so consecutive pieces overlap and no strip
  between them is missed.

Each piece becomes a stroke of its base's patch with its own lifts: a waypoint
``lift_height`` above its first and its last contact waypoint (``contact`` False, stroke
-1), as :func:`planner.tiling.synthesize` makes them; stroke ids are renumbered 0, 1, ...
per patch in the order of the tiled path.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from extraction import Surface
from extraction.runs import true_runs

from ..errors import InvalidConfig
from ..path import SurfacePath


@dataclass(frozen=True)
class PatchParams:
    """Settings of the split.

    Attributes:
        stroke_overlap: arc length by which consecutive pieces of a split stroke overlap
            [m]. 3 cm: more than the tool's IK contact tolerance and the map's 2 cm cell,
            so the strip at the cut is swept by both bases.
        lift_height: height of each piece's lift waypoints above the surface [m]; 5 cm,
            the tiling's default.
        erosion: radius, in cells, of the neighbourhood a cell's reachability needs [-].
            2: the waypoints of a cell lie within half a cell of its centre, so one
            reachable ring of neighbours brackets them, and a second keeps a patch off the
            outer edge of its base's reach, where the tracking IK misses (the base
            placement's cover erodes by 1, ``BaseParams``).
        min_piece: fewest contact waypoints of a piece [-]; 2: a stroke needs a direction.
    """

    stroke_overlap: float = 0.03
    lift_height: float = 0.05
    erosion: int = 2
    min_piece: int = 2

    def __post_init__(self) -> None:
        if not (math.isfinite(self.stroke_overlap) and self.stroke_overlap >= 0.0):
            raise InvalidConfig("must be a non-negative length [m]", field="stroke_overlap")
        if not (math.isfinite(self.lift_height) and self.lift_height > 0.0):
            raise InvalidConfig("must be a positive length [m]", field="lift_height")
        if self.erosion < 0 or self.min_piece < 1:
            raise InvalidConfig("erosion >= 0 and min_piece >= 1 are required")


@dataclass(frozen=True)
class Patches:
    """The patches of a tiled path.

    Attributes:
        paths: per base, its patch (``None`` when it got nothing), length B.
        pieces: per base, the (first, last) tiled-path index of each of its pieces'
            contact waypoints, inclusive; the patch's strokes in order.
        sources: per base, the tiled-path index of each patch waypoint (-1 on the lifts
            the split adds), shape (len(patch),), or ``None`` with no patch.
        unreached: tiled-path indices of contact waypoints no base reaches, shape (U,).
        split_strokes: tiled stroke ids that had to be split.
    """

    paths: tuple[SurfacePath | None, ...]
    pieces: tuple[tuple[tuple[int, int], ...], ...]
    sources: tuple[np.ndarray | None, ...]
    unreached: np.ndarray
    split_strokes: tuple[int, ...]


def eroded(mask: np.ndarray, shape: tuple[int, int], radius: int) -> np.ndarray:
    """Cells whose neighbours within ``radius`` cells (inside the grid) are all in ``mask``.

    Args:
        mask: row-major cell mask, shape (ny * nx,); shape: (ny, nx).
    """
    grid = np.asarray(mask, dtype=bool).reshape(shape)
    out = grid.copy()
    ny, nx = shape
    padded = np.pad(grid, radius, mode="edge")
    for dy in range(-radius, radius + 1):
        for dx in range(-radius, radius + 1):
            out &= padded[radius + dy : radius + dy + ny, radius + dx : radius + dx + nx]
    return out.ravel()


def cell_index(points: np.ndarray, shape: tuple[int, int], cell: tuple[float, float]) -> np.ndarray:
    """Row-major index of the grid cell holding each surface-frame point, shape (M,).

    Args:
        points: surface-frame (x, y), shape (M, 2) [m]; points off the grid go to the
            nearest edge cell.
    """
    ny, nx = shape
    ix = np.clip(np.floor(points[:, 0] / cell[0]).astype(int), 0, nx - 1)
    iy = np.clip(np.floor(points[:, 1] / cell[1]).astype(int), 0, ny - 1)
    return iy * nx + ix


def _split(ok: np.ndarray, arc: np.ndarray, overlap: float) -> tuple[list, np.ndarray]:
    """Pieces (base, start, stop) of one stroke and its unreached waypoints (local indices).

    Args:
        ok: reachability per base and waypoint, shape (B, M); arc: arc length, shape (M,).
    """
    m = ok.shape[1]
    pieces: list[tuple[int, int, int]] = []
    unreached: list[int] = []
    runs = [true_runs(row) for row in ok]
    pos = 0
    while pos < m:
        # Runs of every base containing ``pos``, or starting before it within the overlap.
        best = None
        for b, rs in enumerate(runs):
            for start, stop in rs:
                if start <= pos < stop:
                    back = pos
                    if pieces:
                        # the last waypoint at least ``overlap`` before the previous end
                        lo = np.searchsorted(arc, arc[pos - 1] - overlap, side="right") - 1
                        back = max(start, int(lo), 0)
                    key = (stop, pos - back, -b)
                    if best is None or key > best[0]:
                        best = (key, b, back, stop)
        if best is None:
            unreached.append(pos)
            pos += 1
            continue
        _, b, back, stop = best
        pieces.append((b, back, stop))
        pos = stop
    return pieces, np.array(unreached, dtype=int)


def split_path(
    path: SurfacePath,
    surface: Surface,
    reach: np.ndarray,
    shape: tuple[int, int],
    cell: tuple[float, float],
    margin: np.ndarray | None = None,
    params: PatchParams = PatchParams(),
) -> Patches:
    """Patches of ``path`` (see the module doc).

    Args:
        path: the tiled path (waypoints in the world).
        surface: the surface the path and the grid are on.
        reach: reachable mask per base over the grid's cells, shape (B, ny * nx).
        shape: (ny, nx) of the grid; cell: (dx, dy) [m].
        margin: joint-limit margin per base and cell, shape (B, ny * nx) [rad] (NaN where
            unreachable); ``None`` ranks bases by index only.
        params: the split settings.
    """
    reach = np.asarray(reach, dtype=bool)
    n_bases = reach.shape[0]
    if reach.ndim != 2 or reach.shape[1] != shape[0] * shape[1]:
        raise InvalidConfig(f"reach has shape {reach.shape}, grid {shape}", field="reach")
    safe = np.array([eroded(r, shape, params.erosion) for r in reach]).reshape(reach.shape)
    score = np.zeros(reach.shape) if margin is None else np.nan_to_num(margin, nan=0.0)
    local = surface.to_surface(np.asarray(path.position))
    cells = cell_index(local[:, :2], shape, cell)
    pieces: list[list[tuple[int, int]]] = [[] for _ in range(n_bases)]
    unreached: list[np.ndarray] = []
    split: list[int] = []
    for sid in range(path.n_strokes):
        idx = np.flatnonzero((path.stroke == sid) & path.contact)
        if idx.size == 0:
            continue
        c = cells[idx]
        raw, eroded_ok = reach[:, c], safe[:, c]
        # A waypoint no eroded mask reaches falls back to the raw masks.
        ok = np.where(eroded_ok.any(axis=0), eroded_ok, raw)
        whole = np.flatnonzero(ok.all(axis=1))
        if whole.size:
            b = max(whole.tolist(), key=lambda j: (float(np.mean(score[j, c])), -j))
            pieces[b].append((int(idx[0]), int(idx[-1])))
            continue
        split.append(sid)
        steps = np.linalg.norm(np.diff(local[idx, :2], axis=0), axis=1)
        arc = np.r_[0.0, np.cumsum(steps)]
        found, missed = _split(ok, arc, params.stroke_overlap)
        unreached.append(idx[missed])
        for b, start, stop in found:
            if stop - start >= params.min_piece:
                pieces[b].append((int(idx[start]), int(idx[stop - 1])))
            else:
                unreached.append(idx[start:stop])
    built = [_patch(path, surface, sorted(p), params.lift_height) if p else None for p in pieces]
    lost = np.unique(np.concatenate(unreached)) if unreached else np.zeros(0, dtype=int)
    # A waypoint dropped with a too-short piece may lie in another piece's overlap.
    kept = np.zeros(len(path), dtype=bool)
    for p in pieces:
        for a, z in p:
            kept[a : z + 1] = True
    return Patches(
        paths=tuple(b[0] if b else None for b in built),
        pieces=tuple(tuple(sorted(p)) for p in pieces),
        sources=tuple(b[1] if b else None for b in built),
        unreached=lost[~kept[lost]] if lost.size else lost,
        split_strokes=tuple(split),
    )


def _patch(
    path: SurfacePath, surface: Surface, pieces: list[tuple[int, int]], lift: float
) -> tuple[SurfacePath, np.ndarray]:
    """A surface path of the given pieces (tiled-path index ranges), each with its lifts,
    and the tiled-path index of each of its waypoints (-1 on lifts)."""
    normal = np.asarray(surface.rotation)[:, 2]
    pos, quat, contact, stroke, source = [], [], [], [], []
    for k, (a, z) in enumerate(pieces):
        p = np.asarray(path.position[a : z + 1])
        q = np.asarray(path.orientation[a : z + 1])
        pos += [p[:1] + lift * normal, p, p[-1:] + lift * normal]
        quat += [q[:1], q, q[-1:]]
        contact.append(np.r_[False, np.ones(len(p), bool), False])
        stroke.append(np.r_[-1, np.full(len(p), k), -1])
        source.append(np.r_[-1, np.arange(a, z + 1), -1])
    patch = SurfacePath(
        position=np.concatenate(pos),
        orientation=np.concatenate(quat),
        contact=np.concatenate(contact),
        stroke=np.concatenate(stroke),
        surface=surface,
        tool_class=path.tool_class,
    )
    return patch, np.concatenate(source)
