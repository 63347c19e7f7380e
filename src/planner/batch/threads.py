"""One BLAS thread per batch worker process.

numpy's and scipy's wheels each bundle an OpenBLAS that starts one thread per core.
A batch already runs one worker process per core, so more BLAS threads only compete with
the other workers: planning's matrices are small and gain no wall time from them, while
the extra threads spend CPU time the other workers need. Dask's nannies start their
workers with :data:`SINGLE_THREAD_ENVIRON` (``distributed.nanny.pre-spawn-environ``); the
local pool's forked workers inherit the submitting process's OpenBLAS, already started
with its thread count, so the variables alone would not reach it:
:func:`limit_blas_threads` also sets the loaded OpenBLAS libraries directly.
"""

from __future__ import annotations

import ctypes
import os

__all__ = ["SINGLE_THREAD_ENVIRON", "blas_threads", "limit_blas_threads"]

#: The thread variables Dask's nannies set in their workers by default.
SINGLE_THREAD_ENVIRON = {
    "OMP_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
    "OPENBLAS_NUM_THREADS": "1",
}

#: The thread-count functions of OpenBLAS builds ("get" or "set"): plain, 64-bit integers,
#: and the prefixed builds in the numpy and scipy wheels (scipy-openblas32 and -64).
_NAMES = (
    "openblas_{}_num_threads",
    "openblas_{}_num_threads64_",
    "scipy_openblas_{}_num_threads",
    "scipy_openblas_{}_num_threads64_",
)


def _functions(verb: str) -> dict[str, object]:
    """``openblas_{verb}_num_threads`` of each OpenBLAS loaded in this process, by file.

    Found in ``/proc/self/maps`` (Linux); elsewhere none are found.
    """
    try:
        with open("/proc/self/maps") as f:
            paths = {
                fields[5]
                for fields in (line.rstrip("\n").split(None, 5) for line in f)
                if len(fields) == 6
                and fields[5].startswith("/")
                and "openblas" in fields[5].lower()
            }
    except OSError:
        return {}
    found: dict[str, object] = {}
    for path in sorted(paths):
        try:  # RTLD_NOLOAD: only a library that is already loaded
            lib = ctypes.CDLL(path, mode=os.RTLD_NOLOAD | os.RTLD_LAZY)
        except OSError:
            continue
        for name in _NAMES:
            function = getattr(lib, name.format(verb), None)
            if function is not None:
                found[os.path.basename(path)] = function
                break
    return found


def blas_threads() -> dict[str, int]:
    """Thread count of each OpenBLAS loaded in this process, by library file name."""
    counts = {}
    for name, function in _functions("get").items():
        function.restype = ctypes.c_int  # type: ignore[attr-defined]
        counts[name] = int(function())  # type: ignore[operator]
    return counts


def limit_blas_threads(n: int = 1) -> None:
    """Run BLAS on ``n`` threads in this process: every loaded OpenBLAS, and (through
    the environment) the BLAS and OpenMP libraries loaded later."""
    os.environ.update({key: str(n) for key in SINGLE_THREAD_ENVIRON})
    for function in _functions("set").values():
        function.argtypes = [ctypes.c_int]  # type: ignore[attr-defined]
        function(n)  # type: ignore[operator]
