"""The cleaning score (paper Sec. IV-D, simulated): which part of a surface a tool sweeps.

Notation: points are in the surface frame (x along L, y along W, z the normal) [m].
The tool's footprint is a ``width`` x ``depth`` rectangle centred on the contact point,
``width`` across its working direction ``u`` (a unit 2-vector in the surface plane,
the *heading*) and ``depth`` along it.

Model:

* The swept area of each segment between two consecutive contact samples A, B is the
  Minkowski sum of the segment and the footprint (a zonotope: a hexagon, or a disc
  capsule, see below), rasterized exactly at pixel centres, one scan-line interval per
  (segment, row), vectorised with numpy.
* Uni-directional tools clean only while moving in their working direction: a segment
  counts only when its displacement has a component along ``u`` larger than
  ``CoverageParams.min_forward_step``. Without a heading the working direction is taken
  from the motion itself (every moving segment counts, oriented along its motion).
* Omni-directional tools clean whichever way they move. With a heading their footprint is
  the oriented rectangle (the tool does not turn with its motion); without one it is a
  disc of diameter ``width`` (orientation unknown: it sweeps ``width`` across any
  motion). A stationary omni tool (zero-length segment, or an isolated contact sample)
  covers its footprint.
* A plan's executed coverage (``report.coverage``, ``disc=True``) takes the disc of
  diameter ``width`` for every tool and counts every contact segment: the definition
  ``cleanplan check`` measures (a uni-directional tool's direction is its own check), so
  the planner reports what the check will find.
* The paper's test uses a 10 x 10 grid over the surface: a grid cell is *clean* when at
  least ``clean_fraction`` of it is covered; ``grid_score`` is the fraction of clean cells.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from extraction import Surface

from .errors import InvalidConfig
from .path import SurfacePath
from .tools import Tool

#: Lengths below this are zero [m] (far below any raster cell or sensor noise).
GEOMETRY_EPS = 1e-12
#: A heading shorter than this before normalization is not a direction [-] (a contact
#: frame whose x axis is within 60 degrees of the surface normal).
HEADING_MIN_NORM = 0.5
#: Round-off allowance when comparing a cell's covered fraction with clean_fraction [-].
FRACTION_ROUNDOFF = 1e-12
#: Largest number of (segment, row) scan-line intervals rasterized at once: bounds the
#: temporaries to about 100 MB whatever the input length.
MAX_INTERVALS_PER_CHUNK = 1_000_000


@dataclass(frozen=True)
class CoverageParams:
    """Parameters of the cleaning score.

    Attributes:
        resolution: raster cell size [m]; 2 mm resolves the smallest tool (2 cm deep) well.
        grid: cells per side of the paper's score grid (10 x 10 in Sec. IV-D).
        clean_fraction: a grid cell is clean when at least this fraction is covered [-].
        min_forward_step: a uni-directional segment counts when it moves more than this
            along the working direction [m]; below it the tool is treated as stationary.
    """

    resolution: float = 0.002
    grid: int = 10
    clean_fraction: float = 0.9
    min_forward_step: float = 1e-6

    def __post_init__(self) -> None:
        if not (math.isfinite(self.resolution) and self.resolution > 0):
            raise InvalidConfig(
                f"must be > 0 [m], got {self.resolution}", field="coverage.resolution"
            )
        if int(self.grid) != self.grid or self.grid < 1:
            raise InvalidConfig(
                f"must be a positive integer, got {self.grid}", field="coverage.grid"
            )
        if not 0.0 < self.clean_fraction <= 1.0:
            raise InvalidConfig(
                f"must be in (0, 1], got {self.clean_fraction}", field="coverage.clean_fraction"
            )
        if not (math.isfinite(self.min_forward_step) and self.min_forward_step >= 0):
            raise InvalidConfig(
                f"must be >= 0 [m], got {self.min_forward_step}", field="coverage.min_forward_step"
            )


@dataclass(frozen=True)
class CoverageResult:
    """The score of one sweep over one surface.

    Attributes:
        fraction: covered fraction of the surface area [-].
        grid_score: fraction of the grid x grid cells that are clean [-].
        cells: covered fraction per grid cell, shape (grid, grid); ``cells[j, i]`` is the
            cell j along the surface y axis and i along x.
        raster: covered pixels, shape (ny, nx), bool; pixel (j, i) is centred at
            ``((i + 0.5) * cell_size[0], (j + 0.5) * cell_size[1])`` in the surface frame.
        resolution: the requested raster cell size [m].
        cell_size: the actual pixel size (L / nx, W / ny) [m] (the raster fits the surface).
        params: the parameters used.
    """

    fraction: float
    grid_score: float
    cells: np.ndarray
    raster: np.ndarray
    resolution: float
    cell_size: tuple[float, float]
    params: CoverageParams = field(repr=False)


@dataclass(frozen=True)
class RasterGrid:
    """A pixel grid over a rectangle of the plane: pixel (j, i) centred at
    ``(x0 + (i + 0.5) * dx, y0 + (j + 0.5) * dy)`` [m]."""

    x0: float
    y0: float
    dx: float
    dy: float
    nx: int
    ny: int


def _perp(v: np.ndarray) -> np.ndarray:
    return np.stack([-v[..., 1], v[..., 0]], axis=-1)


def _row_ranges(
    center_y: np.ndarray, half_y: np.ndarray, grid: RasterGrid
) -> tuple[np.ndarray, np.ndarray]:
    lo = np.ceil((center_y - half_y - grid.y0) / grid.dy - 0.5)
    hi = np.floor((center_y + half_y - grid.y0) / grid.dy - 0.5)
    return np.maximum(lo, 0).astype(np.int64), np.minimum(hi, grid.ny - 1).astype(np.int64)


def _expand(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(shape index, row) pairs for every row in [lo, hi] of every shape."""
    counts = np.maximum(hi - lo + 1, 0)
    idx = np.repeat(np.arange(lo.size), counts)
    starts = np.cumsum(counts) - counts
    rows = lo[idx] + (np.arange(idx.size) - starts[idx])
    return idx, rows


def _zonotope_intervals(
    center: np.ndarray, gens: np.ndarray, idx: np.ndarray, y: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """x-interval of rows y through 2D zonotopes (center (S, 2), generators (S, K, 2))."""
    norm = np.linalg.norm(gens, axis=-1)  # (S, K)
    active = norm > GEOMETRY_EPS
    normal = _perp(gens) / np.where(active, norm, 1.0)[..., None]  # (S, K, 2)
    half = np.abs(np.einsum("skd,sjd->skj", normal, gens)).sum(axis=-1)  # (S, K)
    c = np.einsum("skd,sd->sk", normal, center)  # (S, K)
    lo = np.full(y.shape, -np.inf)
    hi = np.full(y.shape, np.inf)
    for k in range(gens.shape[1]):
        # 1-D gathers of generator k's columns (the same values as normal[idx, k, 0], ...;
        # numpy's mixed fancy/scalar indexing is several times slower)
        nx_, ny_ = normal[:, k, 0].take(idx), normal[:, k, 1].take(idx)
        act = active[:, k].take(idx)
        rest = c[:, k].take(idx) - ny_ * y
        h = half[:, k].take(idx)
        steep = act & (np.abs(nx_) > GEOMETRY_EPS)
        safe = np.where(steep, nx_, 1.0)
        a = (rest - h) / safe
        b = (rest + h) / safe
        lo = np.where(steep, np.maximum(lo, np.minimum(a, b)), lo)
        hi = np.where(steep, np.minimum(hi, np.maximum(a, b)), hi)
        flat_out = act & ~steep & (np.abs(rest) > h)
        lo = np.where(flat_out, np.inf, lo)
    return lo, hi


def _fill(
    rows: np.ndarray, xlo: np.ndarray, xhi: np.ndarray, grid: RasterGrid, acc: np.ndarray
) -> None:
    """Add scan-line intervals [xlo, xhi] (pixel centres inside) to the difference array."""
    ok = xlo <= xhi
    rows, xlo, xhi = rows[ok], xlo[ok], xhi[ok]
    ilo = np.maximum(np.ceil((xlo - grid.x0) / grid.dx - 0.5), 0).astype(np.int64)
    ihi = np.minimum(np.floor((xhi - grid.x0) / grid.dx - 0.5), grid.nx - 1).astype(np.int64)
    ok = ilo <= ihi
    rows, ilo, ihi = rows[ok], ilo[ok], ihi[ok]
    stride = grid.nx + 1
    acc += np.bincount(rows * stride + ilo, minlength=acc.size)
    acc -= np.bincount(rows * stride + ihi + 1, minlength=acc.size)


def _chunks(counts: np.ndarray) -> list[slice]:
    out, start, total = [], 0, 0
    for i, c in enumerate(counts):
        if total and total + c > MAX_INTERVALS_PER_CHUNK:
            out.append(slice(start, i))
            start, total = i, 0
        total += int(c)
    out.append(slice(start, counts.size))
    return out


def _rasterize_zonotopes(
    center: np.ndarray, gens: np.ndarray, grid: RasterGrid, acc: np.ndarray
) -> None:
    half_y = np.abs(gens[..., 1]).sum(axis=-1)
    lo, hi = _row_ranges(center[:, 1], half_y, grid)
    for sl in _chunks(np.maximum(hi - lo + 1, 0)):
        idx, rows = _expand(lo[sl], hi[sl])
        y = grid.y0 + (rows + 0.5) * grid.dy
        xlo, xhi = _zonotope_intervals(center[sl], gens[sl], idx, y)
        _fill(rows, xlo, xhi, grid, acc)


def _rasterize_capsules(
    a: np.ndarray, b: np.ndarray, radius: float, grid: RasterGrid, acc: np.ndarray
) -> None:
    center = 0.5 * (a + b)
    d = b - a
    length = np.linalg.norm(d, axis=-1)
    tangent = d / np.where(length > GEOMETRY_EPS, length, 1.0)[:, None]
    gens = np.stack([0.5 * d, radius * _perp(tangent)], axis=1)  # degenerate when d = 0
    half_y = 0.5 * np.abs(d[:, 1]) + radius
    lo, hi = _row_ranges(center[:, 1], half_y, grid)
    for sl in _chunks(np.maximum(hi - lo + 1, 0)):
        idx, rows = _expand(lo[sl], hi[sl])
        y = grid.y0 + (rows + 0.5) * grid.dy
        xlo, xhi = _zonotope_intervals(center[sl], gens[sl], idx, y)
        moving = (length[sl][idx] > GEOMETRY_EPS) & (xlo <= xhi)  # else: no rectangle part
        xlo = np.where(moving, xlo, np.inf)
        xhi = np.where(moving, xhi, -np.inf)
        for end in (a[sl], b[sl]):
            dy = y - end[idx, 1]
            inside = np.abs(dy) <= radius
            half_x = np.sqrt(np.maximum(radius * radius - dy * dy, 0.0))
            xlo = np.where(inside, np.minimum(xlo, end[idx, 0] - half_x), xlo)
            xhi = np.where(inside, np.maximum(xhi, end[idx, 0] + half_x), xhi)
        _fill(rows, xlo, xhi, grid, acc)


def sweep_raster(
    points: np.ndarray,
    contact: np.ndarray,
    grid: RasterGrid,
    width: float,
    depth: float,
    *,
    directional: bool,
    heading: np.ndarray | None = None,
    min_forward_step: float = 0.0,
) -> np.ndarray:
    """Pixels swept by a footprint moving through contact samples (the module's model).

    Args:
        points: sample positions in the plane, shape (N, 2) [m].
        contact: True where the tool touches, shape (N,).
        grid: the pixel grid.
        width: footprint across the working direction [m].
        depth: footprint along the working direction [m].
        directional: True for a uni-directional tool (only forward motion counts).
        heading: unit working directions per sample, shape (N, 2), or ``None``.
        min_forward_step: see :class:`CoverageParams` [m].

    Returns:
        covered pixels, shape (grid.ny, grid.nx), bool.
    """
    p = np.asarray(points, dtype=float)
    c = np.asarray(contact, dtype=bool)
    acc = np.zeros(grid.ny * (grid.nx + 1), dtype=np.int64)
    seg = np.flatnonzero(c[:-1] & c[1:])
    a, b = p[seg], p[seg + 1]
    if not directional:
        prev = np.concatenate([[False], c[:-1]])
        nxt = np.concatenate([c[1:], [False]])
        lone = np.flatnonzero(c & ~prev & ~nxt)
        a, b = np.concatenate([a, p[lone]]), np.concatenate([b, p[lone]])
        seg = np.concatenate([seg, lone])
    d = b - a
    if heading is None and not directional:
        _rasterize_capsules(a, b, 0.5 * width, grid, acc)
    else:
        if heading is None:
            step = np.linalg.norm(d, axis=-1)
            keep = step > max(min_forward_step, GEOMETRY_EPS)
            u = d[keep] / step[keep, None]
        else:
            u = np.asarray(heading, dtype=float)[seg]
            keep = (
                (np.einsum("sd,sd->s", d, u) > min_forward_step)
                if directional
                else np.ones(len(seg), bool)
            )
            u = u[keep]
        a, b, d = a[keep], b[keep], d[keep]
        gens = np.stack([0.5 * depth * u, 0.5 * width * _perp(u), 0.5 * d], axis=1)
        g0, g1, g2 = gens[:, 0], gens[:, 1], gens[:, 2]
        cross = lambda s, t: np.abs(s[:, 0] * t[:, 1] - s[:, 1] * t[:, 0])  # noqa: E731
        area = cross(g0, g1) + cross(g0, g2) + cross(g1, g2)
        full = area > GEOMETRY_EPS**2
        _rasterize_zonotopes(0.5 * (a + b)[full], gens[full], grid, acc)
    return np.cumsum(acc.reshape(grid.ny, grid.nx + 1), axis=1)[:, : grid.nx] > 0


def heading_from_orientation(orientation: np.ndarray, surface: Surface) -> np.ndarray:
    """Working directions in the surface plane from contact-frame orientations.

    Args:
        orientation: unit quaternions (x, y, z, w) in the world, shape (N, 4).
        surface: the surface whose frame the headings are expressed in.

    Returns:
        the contact frames' x axes projected on the surface plane, normalized, shape (N, 2).

    Raises:
        InvalidConfig: an x axis lies too close to the surface normal to give a direction.
    """
    q = np.asarray(orientation, dtype=float)
    x_world = Rotation.from_quat(q).as_matrix()[:, :, 0]
    xy = (x_world @ surface.rotation)[:, :2]
    norm = np.linalg.norm(xy, axis=1)
    bad = np.flatnonzero(norm < HEADING_MIN_NORM)
    if bad.size:
        raise InvalidConfig(
            f"sample {int(bad[0])}: contact-frame x axis is nearly along the surface normal; "
            "no heading",
            field="orientation",
        )
    return xy / norm[:, None]


def coverage(
    points_surface: np.ndarray,
    contact: np.ndarray,
    surface: Surface,
    tool: Tool,
    heading: np.ndarray | None = None,
    params: CoverageParams = CoverageParams(),
    *,
    disc: bool = False,
) -> CoverageResult:
    """Covered fraction and grid score of a tool sweeping over a surface.

    Args:
        points_surface: contact-point positions in the surface frame, shape (N, 3) [m]
            (only x and y are used; the caller decides contact).
        contact: True for samples in contact with the surface, shape (N,).
        surface: the surface being cleaned.
        tool: the tool (its class, width and depth).
        heading: working direction per sample in the surface plane, shape (N, 2) (need
            not be unit length; only contact samples' headings are used), or ``None``
            (see the module docstring).
        params: raster and score parameters.
        disc: the footprint is a disc of diameter ``width`` whatever the tool's class and
            heading, and every contact segment counts (``heading`` is ignored): the
            definition of a plan's executed coverage (``report.coverage``), which
            ``cleanplan check`` measures the same way with its own code.

    Raises:
        InvalidConfig: shapes disagree, or values are NaN / Inf.
    """
    p = np.asarray(points_surface, dtype=float)
    c = np.asarray(contact)
    n = p.shape[0] if p.ndim == 2 else -1
    if p.ndim != 2 or p.shape[1] != 3:
        raise InvalidConfig(f"expected shape (N, 3), got {p.shape}", field="points_surface")
    if c.shape != (n,):
        raise InvalidConfig(f"expected shape ({n},), got {c.shape}", field="contact")
    if not np.all(np.isfinite(p[c.astype(bool)])):
        raise InvalidConfig("NaN or Inf in a contact sample", field="points_surface")
    h = None
    if heading is not None and not disc:
        h = np.asarray(heading, dtype=float)
        if h.shape != (n, 2):
            raise InvalidConfig(f"expected shape ({n}, 2), got {h.shape}", field="heading")
        norm = np.linalg.norm(h, axis=1)
        ok = np.isfinite(norm) & (norm > GEOMETRY_EPS)
        bad = np.flatnonzero(c.astype(bool) & ~ok)
        if bad.size:
            raise InvalidConfig(
                f"sample {int(bad[0])}: the heading of a contact sample must be a finite non-zero "
                "2-vector",
                field="heading",
            )
        h = np.where(ok[:, None], h, [1.0, 0.0]) / np.where(ok, norm, 1.0)[:, None]
    L, W = surface.size
    g = int(params.grid)
    nx = max(g, round(L / params.resolution))
    ny = max(g, round(W / params.resolution))
    grid = RasterGrid(0.0, 0.0, L / nx, W / ny, nx, ny)
    raster = sweep_raster(
        p[:, :2],
        c.astype(bool),
        grid,
        tool.width,
        tool.depth,
        directional=tool.tool_class == "unidirectional" and not disc,
        heading=h,
        min_forward_step=params.min_forward_step,
    )
    ci = np.minimum(((np.arange(nx) + 0.5) * g / nx).astype(np.int64), g - 1)
    cj = np.minimum(((np.arange(ny) + 0.5) * g / ny).astype(np.int64), g - 1)
    cell_id = (cj[:, None] * g + ci[None, :]).ravel()
    total = np.bincount(cell_id, minlength=g * g)
    covered = np.bincount(cell_id, weights=raster.ravel().astype(float), minlength=g * g)
    cells = (covered / total).reshape(g, g)
    raster.setflags(write=False)
    cells.setflags(write=False)
    return CoverageResult(
        fraction=float(raster.mean()),
        grid_score=float(np.mean(cells >= params.clean_fraction - FRACTION_ROUNDOFF)),
        cells=cells,
        raster=raster,
        resolution=float(params.resolution),
        cell_size=(L / nx, W / ny),
        params=params,
    )


def path_coverage(
    path: SurfacePath,
    tool: Tool,
    surface: Surface | None = None,
    params: CoverageParams = CoverageParams(),
) -> CoverageResult:
    """:func:`coverage` of a surface path: its contact column, headings from its orientations.

    Args:
        path: the path (world poses).
        tool: the tool that follows it.
        surface: the surface to score on; default ``path.surface``.

    Raises:
        InvalidConfig: no surface given and the path has none.
    """
    surface = path.surface if surface is None else surface
    if surface is None:
        raise InvalidConfig("the path has no surface; pass one", field="surface")
    return coverage(
        surface.to_surface(path.position),
        path.contact,
        surface,
        tool,
        heading=heading_from_orientation(path.orientation, surface),
        params=params,
    )
