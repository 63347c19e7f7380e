"""One BLAS thread for planning, checking, and each batch worker process.

numpy's and scipy's wheels each bundle an OpenBLAS that starts one thread per core.
Planning's matrices are small (a few hundred rows at most) and gain no wall time from
more threads; on a busy machine they lose a lot: with the second core taken, the dense
sponge plan's timing stage took 1.05 s on two BLAS threads and 0.50-0.57 s on one (the
same bytes either way). So :func:`~planner.pipeline.plan_path`, :func:`~planner.check.check_plan`,
:func:`~planner.reach.grid.reach_map` and the CLI's commands run on one BLAS thread
(:func:`on_one_blas_thread`) when called in the main thread, the caller's setting
restored when they return.

A batch already runs one worker process per core, so more BLAS threads only compete with
the other workers, spending CPU time the other workers need. Dask's nannies start their
workers with :data:`SINGLE_THREAD_ENVIRON` (``distributed.nanny.pre-spawn-environ``); the
local pool's forked workers inherit the submitting process's OpenBLAS, already started
with its thread count, so the variables alone would not reach it:
:func:`limit_blas_threads` also sets the loaded BLAS libraries, through threadpoolctl.
"""

from __future__ import annotations

import contextlib
import functools
import os
import threading
from collections.abc import Callable, Iterator
from typing import ParamSpec, TypeVar

import threadpoolctl

__all__ = [
    "SINGLE_THREAD_ENVIRON",
    "blas_threads",
    "limit_blas_threads",
    "on_one_blas_thread",
    "one_blas_thread",
]

P = ParamSpec("P")
R = TypeVar("R")

#: The thread variables Dask's nannies set in their workers by default.
SINGLE_THREAD_ENVIRON = {
    "OMP_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
    "OPENBLAS_NUM_THREADS": "1",
}


def blas_threads() -> dict[str, int]:
    """Thread count of each BLAS library loaded in this process, by library file name."""
    return {
        os.path.basename(info["filepath"]): int(info["num_threads"])
        for info in threadpoolctl.threadpool_info()
        if info.get("user_api") == "blas"
    }


def limit_blas_threads(n: int = 1) -> None:
    """Run BLAS on ``n`` threads in this process: every loaded BLAS library, and (through
    the environment) the BLAS and OpenMP libraries loaded later."""
    os.environ.update({key: str(n) for key in SINGLE_THREAD_ENVIRON})
    threadpoolctl.threadpool_limits(limits=n, user_api="blas")


@contextlib.contextmanager
def one_blas_thread() -> Iterator[None]:
    """BLAS on one thread (every loaded BLAS library) inside the block, restored after;
    about 1 ms to enter and leave. In the main thread only: elsewhere the block changes
    nothing, since the OpenBLAS that numpy's and scipy's wheels bundle neither applies a
    count set from another thread there nor reliably restores it (measured: a limit set
    in a thread read 2 there, and a restore from a thread left the main thread at 1)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    with threadpoolctl.threadpool_limits(limits=1, user_api="blas"):
        yield


def on_one_blas_thread(func: Callable[P, R]) -> Callable[P, R]:
    """``func`` run inside :func:`one_blas_thread`."""

    @functools.wraps(func)
    def wrapper(*args: P.args, **kwargs: P.kwargs) -> R:
        with one_blas_thread():
            return func(*args, **kwargs)

    return wrapper
