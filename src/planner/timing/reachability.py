"""TOPP-RA's two passes, run on toppra's own solver wrapper without its per-stage overhead.

``toppra.algorithm.TOPPRA.compute_parameterization`` spends most of its time in Python
around its solver: per stage it allocates arrays, checks them for NaN through numpy and
asks the logger whether it debugs, and that costs about twice the stage's two Cython LP
solves (a dense stroke has over 1000 stages, solved twice per piece).
:func:`time_optimal` runs the same algorithm, stage for stage, on the algorithm's own
``solver_wrapper`` (toppra's seidel wrapper here), with the same LP calls, the same
arguments and the same arithmetic on their results, so its profile is toppra's bit for
bit (``tests/test_timing_reachability.py`` holds it to that):

1. the controllable sets ``K[i]``, backward from ``K[N] = [sd_end^2, sd_end^2]``, each
   the range of ``x`` [1/s^2] from which stage ``i + 1``'s set is reachable, its lower
   end floored at 0; a NaN ends the pass and the result is ``FailUncontrollable``;
2. ``FailUncontrollable`` too when ``sd_start^2`` is outside ``K[0]`` by more than
   toppra's ``SMALL``;
3. the greedy forward pass: the largest ``u`` keeping ``x + 2 delta u`` in ``K[i + 1]``,
   the next ``x`` lowered by toppra's ``TINY`` or 0.01 % and clamped into ``K[i + 1]``;
   a failed stage lowers the current ``x`` and is tried again, at most ``MAX_TRIES``
   times, then the rest is NaN and the result ``ErrUnknown``.

The result is written into ``algo.problem_data`` (``K``, ``sd_vec``, ``sdd_vec``,
``return_code``) as toppra does, which is then returned.
"""

from __future__ import annotations

import math

import numpy as np
from toppra.algorithm import TOPPRA, ParameterizationData, ParameterizationReturnCode
from toppra.constants import MAX_TRIES, SMALL, TINY

__all__ = ["time_optimal"]


def _controllable_sets(solver, n: int, x_end: float) -> np.ndarray:
    """Controllable sets (n + 1, 2) [1/s^2], or with NaN where the pass stopped."""
    sets = np.zeros((n + 1, 2))
    sets[n] = (x_end, x_end)
    solve = solver.solve_stagewise_optim
    upper = np.zeros(solver.get_no_vars())
    upper[0] = 1e-9
    upper[1] = -1.0
    lower = -upper
    low = high = x_end
    solver.setup_solver()
    for i in range(n - 1, -1, -1):
        x_high = solve(i, None, upper, math.nan, math.nan, low, high)[1]
        x_low = solve(i, None, lower, math.nan, math.nan, low, high)[1]
        if x_low < 0:
            x_low = 0.0
        sets[i, 0] = x_low
        sets[i, 1] = x_high
        if math.isnan(x_low) or math.isnan(x_high):
            return sets
        low, high = x_low, x_high
    solver.close_solver()
    return sets


def _forward(solver, n: int, sets: np.ndarray, x_start: float) -> tuple[np.ndarray, np.ndarray]:
    """Greedy forward pass: squared path speeds (n + 1,) [1/s^2] and path accelerations
    (n,) [1/s^2], NaN from a stage that failed ``MAX_TRIES`` times."""
    deltas = solver.get_deltas()
    solve = solver.solve_stagewise_optim
    xs = np.zeros(n + 1)
    xs[0] = x_start
    us = np.zeros(n)
    cost = np.zeros(solver.get_no_vars())
    cost[1] = -1.0
    tries = 0
    solver.setup_solver()
    i = 0
    x = xs[0]
    while i < n:
        low, high = sets[i + 1]
        u = math.nan
        if not math.isnan(x):
            cost[0] = -2 * deltas[i]
            u = solve(i, None, cost, x, x, low, high)[0]
        if math.isnan(u):
            if tries < MAX_TRIES:
                x = xs[i] = max(x - TINY, 0.999 * x)
                tries += 1
                continue
            xs[i + 1 :] = np.nan
            break
        tries = 0
        us[i] = u
        step = x + 2 * deltas[i] * u
        step = max(step - TINY, 0.9999 * step)
        x = xs[i + 1] = min(high, max(low, step))
        i += 1
    solver.close_solver()
    return xs, us


def time_optimal(algo: TOPPRA, sd_start: float, sd_end: float) -> ParameterizationData:
    """TOPP-RA's time-optimal profile from path speed ``sd_start`` to ``sd_end`` [1/s]
    (both >= 0) on ``algo``'s grid, constraints and solver; returns
    ``algo.problem_data`` with ``K``, ``sd_vec`` [1/s], ``sdd_vec`` [1/s^2] and
    ``return_code`` set as ``algo.compute_parameterization`` sets them."""
    if sd_start < 0 or sd_end < 0:
        raise ValueError(f"path speeds must be >= 0, got {sd_start} and {sd_end}")
    solver = algo.solver_wrapper
    n = solver.get_no_stages()
    data = algo.problem_data
    sets = _controllable_sets(solver, n, sd_end**2)
    if np.isnan(sets).any():  # toppra keeps no sets then
        data.return_code = ParameterizationReturnCode.FailUncontrollable
        return data
    data.K = sets
    x_start = sd_start**2
    if x_start + SMALL < sets[0, 0] or sets[0, 1] + SMALL < x_start:
        data.return_code = ParameterizationReturnCode.FailUncontrollable
        return data
    xs, us = _forward(solver, n, sets, x_start)
    data.sd_vec = np.sqrt(xs)
    data.sdd_vec = np.copy(us)
    ok = not np.isnan(data.sd_vec).any()
    data.return_code = (
        ParameterizationReturnCode.Ok if ok else ParameterizationReturnCode.ErrUnknown
    )
    return data
