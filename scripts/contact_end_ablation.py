#!/usr/bin/env python3
"""What limits contact ends found from positions alone: the simulator's hand, one part off.

Usage::

    python scripts/contact_end_ablation.py [--cases 200] [--json OUT.json]

Draws the curved-part cases of :func:`extraction.simulator.random_surface_case` (every
fourth seed of ``range(--cases)``) with the simulator's defaults and again with one part
of the simulated hand or sensor switched off at a time (sensor noise, hand tremor,
pressing variation, then all three), extracts each from positions alone with the
training plane given (as the acceptance tests do), and prints, per variant, how many
true contact ends (touch-down and lift-off of each true contact run) the extraction puts
within 2 samples of the truth, the median and the largest error [samples]. Seeded: the
same command prints the same table. Nothing here is a target: the acceptance tests hold
the bars (tests/test_extraction_styles_acceptance.py).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

import numpy as np

# The installed package (pip install -e .), as the other scripts: putting src/ on
# sys.path here would leak into every process spawned after an import of this module
# (the test suite's Dask workers would import a tree without its robot files).
from extraction import extract_pattern
from extraction.errors import DemonstrationRejected
from extraction.io_atomic import write_text_atomic
from extraction.simulator import DEFAULT_SIM_PARAMS, random_surface_case

#: An end within this many samples of the truth counts as found (issue 12's bar).
WITHIN = 2

#: Variants: name -> SimParams fields set to 0.
VARIANTS: dict[str, tuple[str, ...]] = {
    "simulator defaults": (),
    "no sensor noise": ("sensor_noise",),
    "no hand tremor": ("tremor_amplitude",),
    "no pressing variation": ("press_amplitude",),
    "none of the three": ("sensor_noise", "tremor_amplitude", "press_amplitude"),
}


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    edges = np.flatnonzero(np.diff(np.r_[0, mask.astype(int), 0]))
    return list(zip(edges[::2].tolist(), edges[1::2].tolist(), strict=True))


def end_errors(detected: np.ndarray, truth: np.ndarray) -> list[int]:
    """Per true contact run, the signed start and stop errors [samples] of the detected
    runs overlapping it (first start, last stop); len(truth) each when none does."""
    found = _runs(detected)
    out: list[int] = []
    for a, b in _runs(truth):
        hit = [(x, y) for x, y in found if y > a and x < b]
        out += [hit[0][0] - a, hit[-1][1] - b] if hit else [len(truth), len(truth)]
    return out


def measure(n_cases: int, zeroed: tuple[str, ...]) -> dict:
    """Errors of every curved case's contact ends with the ``zeroed`` SimParams at 0."""
    params = dataclasses.replace(DEFAULT_SIM_PARAMS, **dict.fromkeys(zeroed, 0.0))
    errors: list[int] = []
    refused = 0
    for seed in range(n_cases):
        case = random_surface_case(seed, params)
        if case.truth["kind"] != "curved":
            continue
        try:
            res = extract_pattern(case.demonstration, case.surface)
        except DemonstrationRejected:
            refused += 1
            continue
        errors += end_errors(res.segmentation.contact, case.contact)
    err = np.abs(np.asarray(errors, dtype=int))
    return {
        "ends": int(err.size),
        "within": int(np.sum(err <= WITHIN)),
        "median": float(np.median(err)) if err.size else None,
        "max": int(err.max()) if err.size else None,
        "refused": refused,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cases", type=int, default=200, help="seeds drawn (a quarter are curved)")
    ap.add_argument("--json", type=Path, help="also write the table as JSON")
    args = ap.parse_args(argv)
    if args.cases < 4:
        ap.error("--cases must be at least 4 (every fourth seed is a curved part)")
    table = {}
    print(f"| variant | ends within {WITHIN} samples | median | max | refused |")
    print("|---|---|---|---|---|")
    for name, zeroed in VARIANTS.items():
        row = measure(args.cases, zeroed)
        table[name] = row
        share = row["within"] / max(1, row["ends"])
        print(
            f"| {name} | {row['within']}/{row['ends']} ({100 * share:.1f} %) | "
            f"{row['median']} | {row['max']} | {row['refused']} |",
            flush=True,
        )
    if args.json:
        write_text_atomic(args.json, json.dumps(table, indent=2, sort_keys=True) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
