"""Same-process A/B of the IK tracking: the planner.ik of a git revision against the tree's.

The old package is extracted with ``git archive`` and imported as ``planner.ik_old``
(its relative imports resolve to the tree's other packages). Both run, alternating, on
the inputs of ``scripts/bench.py``'s IK section (the tracking loop from the seed, as
``our_tracking`` measures it: sweeper and sponge standard paths) and on every
``solve_ik`` call of the dense sponge plan's IK stage (recorded once from
``plan_pattern``). CPU time (``time.process_time``), minimum of the repeats; the joint
paths of the two are compared (largest difference [rad]).

    PYTHONPATH=src python scripts/ik_speed_ab.py --base dcc1657 --repeat 6
"""

from __future__ import annotations

import argparse
import importlib.util
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))


def load_old(rev: str, folder: Path):
    """planner.ik at ``rev`` as the package ``planner.ik_old``."""
    archive = subprocess.run(
        ["git", "-C", str(ROOT), "archive", rev, "src/planner/ik"], check=True, capture_output=True
    ).stdout
    subprocess.run(["tar", "-x", "-C", str(folder)], input=archive, check=True)
    pkg = folder / "src" / "planner" / "ik"
    spec = importlib.util.spec_from_file_location(
        "planner.ik_old", pkg / "__init__.py", submodule_search_locations=[str(pkg)]
    )
    mod = importlib.util.module_from_spec(spec)
    sys.modules["planner.ik_old"] = mod
    spec.loader.exec_module(mod)
    return mod


def dense_calls():
    """The (args, kwargs) of every solve_ik call of the dense sponge plan's IK stage."""
    import bench
    import planner.pipeline as pipeline

    calls = []
    real = pipeline.solve_ik

    def recording(*args, **kwargs):
        calls.append((args, kwargs))
        return real(*args, **kwargs)

    pipeline.solve_ik = recording
    try:
        options = pipeline.PlanOptions(tiling=bench.TilingParams(resample_step=bench.DENSE_STEP))
        pipeline.plan_pattern(bench.sample_pattern("sponge"), bench.STANDARD_SURFACE, options)
    finally:
        pipeline.solve_ik = real
    return calls


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", default="HEAD", help="git revision of the old planner.ik")
    ap.add_argument("--repeat", type=int, default=6)
    ap.add_argument("--cases", default="sweeper,sponge,dense")
    args = ap.parse_args()

    import bench
    from planner.ik import IKParams, solve_ik
    from planner.ik.targets import make_targets
    from planner.ik.tracking import _Problem as New
    from planner.pipeline import get_robot

    tmp = tempfile.TemporaryDirectory()
    old = load_old(args.base, Path(tmp.name))
    from planner.ik_old.tracking import _Problem as Old

    robot = get_robot()
    params = IKParams()
    cases = {}
    wanted = args.cases.split(",")
    for name in ("sweeper", "sponge"):
        if name not in wanted:
            continue
        path, tool = bench.standard_path(name)
        cls = tool.tool_class
        theta0 = solve_ik(path, robot, tool.offset, tool_class=cls).path.angles[0]
        off = np.asarray(tool.offset, dtype=float)
        targets = make_targets(path, params)
        runs = []
        for problem in (Old, New):
            prob = problem(robot, off, params, cls)
            runs.append(lambda p=prob, t=targets, s=theta0: p.track(t, s)[0])
        cases[name] = (len(path), runs)
    if "dense" in wanted:
        calls = dense_calls()
        n = sum(len(c[0][0]) for c in calls)

        def stage(fn):
            return lambda: [fn(*a, **k).path.angles for a, k in calls]

        cases["dense"] = (n, [stage(old.solve_ik), stage(solve_ik)])

    print(f"base {args.base}; CPU time, min of {args.repeat} alternating repeats")
    for name, (n, (run_old, run_new)) in cases.items():
        times = ([], [])
        outs = [None, None]
        for _ in range(args.repeat):
            for i, fn in enumerate((run_old, run_new)):
                t0 = time.process_time()
                outs[i] = fn()
                times[i].append(time.process_time() - t0)
        a, b = outs
        if isinstance(a, list):
            diff = max(float(np.max(np.abs(x - y))) for x, y in zip(a, b, strict=True))
            same = all(x.tobytes() == y.tobytes() for x, y in zip(a, b, strict=True))
        else:
            diff, same = float(np.max(np.abs(a - b))), a.tobytes() == b.tobytes()
        t_old, t_new = min(times[0]), min(times[1])
        print(
            f"{name:8s} {n:5d} wp: old {t_old / n * 1e6:7.1f} us/wp, new {t_new / n * 1e6:7.1f}"
            f" us/wp, old/new {t_old / t_new:5.2f}x; max |d angle| {diff:.2e} rad"
            f"{' (bytes equal)' if same else ''}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
