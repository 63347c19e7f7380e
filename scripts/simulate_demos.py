"""Write simulated demonstrations: the six bundled samples, or one demo with its truth.

Usage:
    python scripts/simulate_demos.py                      # the samples -> src/extraction/samples/
    python scripts/simulate_demos.py --tool sponge --seed 3 -o demo.csv
    python scripts/simulate_demos.py --random 42 -o demo.csv

A single demo is written as ``demo.csv`` with ``demo.json`` (the ground truth) and
``demo.surface.yaml`` (its training surface) beside it.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import yaml

from extraction.demonstration import save_demonstration_csv
from extraction.io_atomic import write_text_atomic
from extraction.simulator import (
    SAMPLE_SURFACE,
    STYLES,
    TOOLS,
    SimulatedDemo,
    random_case,
    sample_demo,
    simulate,
)

SAMPLES_DIR = Path(__file__).resolve().parents[1] / "src" / "extraction" / "samples"


def _surface_yaml(demo: SimulatedDemo) -> str:
    return yaml.safe_dump(demo.surface.to_dict(), default_flow_style=None, sort_keys=False)


def write_samples(out_dir: Path) -> list[Path]:
    """The six samples ``<tool>.csv`` and the shared ``training.yaml`` in ``out_dir``."""
    written = []
    for tool in TOOLS:
        demo = sample_demo(tool)
        path = out_dir / f"{tool}.csv"
        save_demonstration_csv(demo.demonstration, path)
        written.append(path)
    path = out_dir / "training.yaml"
    text = yaml.safe_dump(SAMPLE_SURFACE.to_dict(), default_flow_style=None, sort_keys=False)
    write_text_atomic(path, text)
    return written + [path]


def write_one(demo: SimulatedDemo, out: Path) -> list[Path]:
    """``out`` (CSV), ``out`` with .json (truth) and .surface.yaml (training surface)."""
    save_demonstration_csv(demo.demonstration, out)
    truth_path = out.with_suffix(".json")
    write_text_atomic(truth_path, json.dumps(demo.truth, indent=1, sort_keys=True) + "\n")
    surface_path = out.with_suffix(".surface.yaml")
    write_text_atomic(surface_path, _surface_yaml(demo))
    return [out, truth_path, surface_path]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tool", choices=TOOLS, help="simulate one demo of this tool")
    ap.add_argument("--seed", type=int, default=0, help="seed of that demo (default 0)")
    ap.add_argument("--style", choices=STYLES, help="pattern style (default: the tool's)")
    ap.add_argument("--axis", choices=("x", "y"), default="y", help="application axis")
    ap.add_argument("--partial", action="store_true", help="last stroke partial")
    ap.add_argument("--irregular", action="store_true", help="jittered, dropped samples")
    ap.add_argument("--random", type=int, metavar="SEED", help="write random_case(SEED)")
    ap.add_argument("-o", "--output", type=Path, help="CSV path of the single demo")
    ap.add_argument("--samples-dir", type=Path, default=SAMPLES_DIR,
                    help="where the bundled samples go (default: the package)")  # fmt: skip
    args = ap.parse_args(argv)
    if args.tool is None and args.random is None:
        paths = write_samples(args.samples_dir)
    else:
        if args.tool is not None and args.random is not None:
            ap.error("give --tool or --random, not both")
        if args.output is None:
            ap.error("-o/--output is required with --tool or --random")
        if args.random is not None:
            demo = random_case(args.random)
        else:
            demo = simulate(args.tool, seed=args.seed, style=args.style,
                            application_axis=args.axis, partial_stroke=args.partial,
                            irregular_sampling=args.irregular)  # fmt: skip
        paths = write_one(demo, args.output)
    for path in paths:
        print(f"{path}  {path.stat().st_size} bytes", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
