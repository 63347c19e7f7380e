"""A demonstration in 3D with the pattern extracted from it (``view PATTERN --demo DEMO``).

The demonstration is segmented again (``extract_pattern`` on the pattern's training
surface, default thresholds) to show what the extraction saw: every sample as a thin grey
line, the contact samples as blue points, each stroke (the trimmed application of a
repetition) in its own colour, the lift-off peaks as red points, and the chosen pattern
(its (a, r, z) rows placed at the pattern's ``start`` on the training surface) as a thick
black line. Like :mod:`planner.demo`, this module sits at the edge and uses extraction.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from .drawing import SURFACE_GREY, TABLE_BROWN
from .robot_meshes import wxyz

#: Stroke colours (cycled), RGB 0-255.
STROKE_COLOURS = ((230, 120, 20), (30, 150, 60), (150, 60, 190), (20, 160, 170), (200, 40, 90))


def pattern_on_surface(pattern) -> np.ndarray:
    """The pattern's rows placed at its start, in the training-surface frame, shape (M, 3) [m]."""
    a, r, z = pattern.points[:, 0], pattern.points[:, 1], pattern.points[:, 2]
    xy = {"x": np.zeros_like(a), "y": np.zeros_like(a)}
    xy[pattern.application_axis] = pattern.application_sign * a
    xy[pattern.repetition_axis] = pattern.repetition_sign * r
    return np.column_stack([pattern.start[0] + xy["x"], pattern.start[1] + xy["y"], z])


def pattern_params(pattern):
    """The ``ExtractionParams`` a pattern was extracted with (its ``parameters``; the
    names that are not thresholds, such as ``alternating``, are left out)."""
    import dataclasses

    from extraction import ExtractionParams

    names = {f.name for f in dataclasses.fields(ExtractionParams)}
    given = {k: v for k, v in pattern.parameters.items() if k in names}
    return ExtractionParams(**given)


def draw_demo(
    server,
    data: dict,
    source: str | None,
    demo: str | Path,
    *,
    topic: str | None = None,
    load_params=None,
    progress: Callable[[str], None] | None = None,
) -> np.ndarray:
    """Draw a demonstration and its pattern; returns the point the camera looks at (3,) [m].

    The demonstration is read with ``topic`` and ``load_params`` (``LoadParams``, default
    the defaults) and segmented again with the thresholds the pattern was extracted with
    (its ``parameters``), on its training surface.
    """
    from extraction import CleaningPattern, LoadParams, extract_pattern, load_demonstration

    pattern = CleaningPattern.from_dict(data, source=source)
    surface = pattern.training_surface
    if progress:
        progress(f"view: segmenting {demo}")
    recording = load_demonstration(str(demo), topic=topic, params=load_params or LoadParams())
    seg = extract_pattern(recording, surface, pattern_params(pattern)).segmentation
    rotation = surface.rotation
    length, width = surface.size
    centre = surface.to_world(np.array([[0.5 * length, 0.5 * width, 0.0]]))[0]
    server.scene.add_box(
        "/demo/surface",
        color=SURFACE_GREY,
        dimensions=(length, width, 0.004),
        position=tuple(centre - 0.002 * rotation[:, 2]),
        wxyz=wxyz(rotation),
    )
    server.scene.add_box(
        "/demo/table",
        color=TABLE_BROWN,
        dimensions=(length + 0.1, width + 0.1, 0.03),
        position=tuple(centre - 0.02 * rotation[:, 2]),
        wxyz=wxyz(rotation),
    )
    world = surface.to_world(seg.points)
    pairs = np.stack([world[:-1], world[1:]], axis=1)
    server.scene.add_line_segments("/demo/samples", pairs, (160, 160, 160), thickness=0.0015)
    contact = world[seg.contact]
    if contact.size:
        server.scene.add_point_cloud(
            "/demo/contact", contact, (40, 90, 220), point_size=0.004, point_shape="circle"
        )
    for k, (start, stop) in enumerate(seg.applications):
        stroke = world[start:stop]
        if len(stroke) > 1:
            server.scene.add_line_segments(
                f"/demo/strokes/{k}",
                np.stack([stroke[:-1], stroke[1:]], axis=1),
                STROKE_COLOURS[k % len(STROKE_COLOURS)],
                thickness=0.005,
            )
    if len(seg.lift_peaks):
        server.scene.add_point_cloud(
            "/demo/lifts",
            world[seg.lift_peaks],
            (220, 40, 40),
            point_size=0.012,
            point_shape="circle",
        )
    chosen = surface.to_world(pattern_on_surface(pattern)) + 0.003 * rotation[:, 2]
    server.scene.add_line_segments(
        "/demo/pattern", np.stack([chosen[:-1], chosen[1:]], axis=1), (20, 20, 20), thickness=0.007
    )
    server.scene.add_label(
        "/demo/legend",
        f"{len(seg.applications)} strokes, {len(seg.lift_peaks)} lifts; black: the pattern",
        position=tuple(world[np.argmax(world[:, 2])] + np.array([0.0, 0.0, 0.05])),
    )
    return centre
