"""Same-process A/B of the IK tracking: the planner.ik of a git revision against the tree's.

The old package is extracted with ``git archive`` and imported as ``planner.ik_old``
(its relative imports resolve to the tree's other packages). Both run, alternating, on
the inputs of ``scripts/bench.py``'s IK section (the tracking loop from the seed, as
``our_tracking`` measures it: sweeper and sponge standard paths) and on every
``solve_ik`` call of the dense sponge plan's IK stage (recorded once from
``plan_pattern``), and with ``--cases`` on the UR5's and the Panda's sponge plans (the
standard tiling on a surface of their work area); ``--no-collisions`` tracks the sweeper
and sponge paths without collision avoidance. CPU time (``time.process_time``), minimum of the repeats; the joint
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


#: Other robots' plans (``--cases``): robot, surface (size, origin [m]) of its work area.
ROBOT_CASES = {
    "ur5": ("ur5", ((0.30, 0.40), (0.30, -0.10, 0.0))),
    "panda": ("panda", ((0.30, 0.40), (0.30, -0.20, 0.0))),
}


def dense_calls(robot: str | None = None, surface=None, step: float | None = None):
    """The (args, kwargs) of every solve_ik call of a plan's IK stage: by default the
    dense sponge plan's (the PR2 on the bench's standard surface at its dense step)."""
    import bench
    import planner.pipeline as pipeline
    from planner.errors import PlanningError

    if robot is None:
        surface, step = bench.STANDARD_SURFACE, bench.DENSE_STEP
    calls = []
    real = pipeline.solve_ik

    def recording(*args, **kwargs):
        calls.append((args, kwargs))
        return real(*args, **kwargs)

    pipeline.solve_ik = recording
    try:
        tiling = bench.TilingParams() if step is None else bench.TilingParams(resample_step=step)
        options = pipeline.PlanOptions(robot=robot, tiling=tiling)
        try:
            pipeline.plan_pattern(bench.sample_pattern("sponge"), surface, options)
        except PlanningError as exc:  # a later stage's failure: the IK calls are made
            print(f"({robot} plan: {type(exc).__name__} after the IK stage)")
    finally:
        pipeline.solve_ik = real
    return calls


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", default="HEAD", help="git revision of the old planner.ik")
    ap.add_argument("--repeat", type=int, default=6)
    ap.add_argument(
        "--cases", default="sweeper,sponge,dense", help="of sweeper,sponge,dense,ur5,panda"
    )
    ap.add_argument(
        "--no-collisions",
        action="store_true",
        help="sweeper and sponge without collision avoidance (IKParams.avoid_collisions)",
    )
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
    params = IKParams(avoid_collisions=not args.no_collisions)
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

    def stage(fn, calls):
        return lambda: [fn(*a, **k).path.angles for a, k in calls]

    for name in ("dense", *ROBOT_CASES):
        if name not in wanted:
            continue
        if name == "dense":
            calls = dense_calls()
        else:
            robot_name, (size, origin) = ROBOT_CASES[name]
            calls = dense_calls(robot_name, bench.Surface(size=size, origin=origin, yaw=0.0))
        n = sum(len(c[0][0]) for c in calls)
        cases[name] = (n, [stage(old.solve_ik, calls), stage(solve_ik, calls)])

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
