"""One BLAS thread per batch worker process.

numpy's and scipy's wheels each bundle an OpenBLAS that starts one thread per core.
A batch already runs one worker process per core, so more BLAS threads only compete with
the other workers: planning's matrices are small and gain no wall time from them, while
the extra threads spend CPU time the other workers need. Dask's nannies start their
workers with :data:`SINGLE_THREAD_ENVIRON` (``distributed.nanny.pre-spawn-environ``); the
local pool's forked workers inherit the submitting process's OpenBLAS, already started
with its thread count, so the variables alone would not reach it:
:func:`limit_blas_threads` also sets the loaded BLAS libraries, through threadpoolctl.
"""

from __future__ import annotations

import os

import threadpoolctl

__all__ = ["SINGLE_THREAD_ENVIRON", "blas_threads", "limit_blas_threads"]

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
