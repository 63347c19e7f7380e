"""The simulated cleaning score of a demonstration or a path (paper Sec. IV-D).

The paper scores a cleaning run by laying paper cuts (or marker) on a 10 x 10 grid
and counting what was cleaned. Here the tool's footprint is swept over the contact
samples (:mod:`planner.coverage`) and both the covered fraction of the surface and
the 10 x 10 grid score are reported. For uni-directional tools only motion along the
working direction (the contact frame's x axis, read from the samples' orientation)
counts.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from extraction import Surface

from .coverage import CoverageParams, CoverageResult, coverage
from .tools import Tool

#: Demonstration samples within this height of the surface plane count as contact [m].
#: Demonstrations carry sensor noise (~0.5 mm) and press the tool by ~1 mm; 5 mm keeps
#: every pressed sample and no sample of a lift (lifts rise several centimetres).
DEMO_CONTACT_HEIGHT = 0.005


@dataclass(frozen=True)
class ScoreResult:
    """A cleaning score.

    Attributes:
        kind: ``"demonstration"`` or ``"path"``.
        source: the scored file, or ``"<memory>"``.
        tool: the tool whose footprint was swept.
        surface: the scored surface.
        points_surface: samples in the surface frame, shape (N, 3) [m].
        contact: contact mask, shape (N,).
        coverage: the coverage result (fraction, grid score, raster).
    """

    kind: str
    source: str
    tool: Tool
    surface: Surface
    points_surface: np.ndarray
    contact: np.ndarray
    coverage: CoverageResult

    def summary(self) -> dict:
        """JSON-able summary: coverage fraction, grid score and what was scored."""
        return {
            "kind": self.kind,
            "source": self.source,
            "tool": self.tool.name,
            "tool_class": self.tool.tool_class,
            "surface": self.surface.to_dict(),
            "samples": int(len(self.contact)),
            "contact_samples": int(np.count_nonzero(self.contact)),
            "coverage": round(float(self.coverage.fraction), 6),
            "grid_score": round(float(self.coverage.grid_score), 6),
            "grid": [[round(float(v), 4) for v in row] for row in self.coverage.cells],
        }


def working_direction(orientation: np.ndarray, surface: Surface) -> np.ndarray:
    """Contact-frame x axes projected into the surface plane, unit 2D, shape (N, 2).

    Args:
        orientation: contact-frame quaternions (x, y, z, w) in the world, shape (N, 4).
        surface: the surface whose frame the directions are expressed in.
    """
    x_world = Rotation.from_quat(np.asarray(orientation, dtype=float)).apply([1.0, 0.0, 0.0])
    h = (x_world @ surface.rotation)[:, :2]
    norm = np.linalg.norm(h, axis=1, keepdims=True)
    return h / np.where(norm > 1e-9, norm, 1.0)


def score_poses(
    position: np.ndarray,
    orientation: np.ndarray,
    surface: Surface,
    tool: Tool,
    *,
    contact: np.ndarray | None = None,
    kind: str = "path",
    source: str = "<memory>",
    contact_height: float = DEMO_CONTACT_HEIGHT,
    on_plane: bool = False,
    params: CoverageParams | None = None,
) -> ScoreResult:
    """Score contact-frame poses on ``surface`` with ``tool``.

    Args:
        position: contact points in the world, shape (N, 3) [m].
        orientation: contact-frame quaternions (x, y, z, w), shape (N, 4).
        surface: the surface to score on.
        tool: the tool whose footprint is swept.
        contact: contact mask, shape (N,) (a path's contact column, or a curved part's
            known contact); when ``None`` (a demonstration), samples within
            ``contact_height`` [m] of the surface plane count as contact.
        on_plane: a flagged sample counts only within ``contact_height`` of the plane too
            (a path: one made for another surface, 1 m lower or tilted, cleans nothing of
            this one).
        kind: what is scored, for the summary.
        source: where it came from, for the summary.
        contact_height: see :data:`DEMO_CONTACT_HEIGHT` [m].
        params: raster resolution and grid-score parameters.
    """
    params = CoverageParams() if params is None else params
    pts = surface.to_surface(position)
    near = np.abs(pts[:, 2]) <= contact_height
    if contact is None:
        contact = near
    elif on_plane:
        contact = np.asarray(contact, dtype=bool) & near
    heading = working_direction(orientation, surface)
    cov = coverage(
        pts, np.asarray(contact, dtype=bool), surface, tool, heading=heading, params=params
    )
    return ScoreResult(kind, source, tool, surface, pts, np.asarray(contact, dtype=bool), cov)
