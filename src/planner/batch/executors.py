"""Where batch jobs run: a local process pool, a Dask cluster, or this process.

Every executor turns a list of :class:`~planner.batch.runner.JobTask` into exactly one
:class:`~planner.batch.runner.JobOutcome` per task, in completion order, and never lets
one job's failure stop the others:

* :class:`LocalPool` (default): ``concurrent.futures.ProcessPoolExecutor`` with one
  process per core. A worker that dies (segfault, ``os._exit``, out of memory) breaks
  the pool; the pool is recreated and the jobs that were running are run again one at
  a time, so that only the job that kills its worker on its own is marked ``error``.
* :class:`DaskCluster`: ``distributed.Client(address).submit`` / ``as_completed``.
* :class:`Inline`: in this process, one job after another (no isolation from crashes).

Each worker loads the robot models once (:func:`planner.batch.stages.warm_up`): the
pool's ``initializer``, a Dask worker plugin.

The local pool's workers run BLAS on one thread each
(:func:`~planner.threads.limit_blas_threads`), as Dask's nannies start their
workers: one worker per core already uses the cores, and a forked worker would otherwise
keep the submitting process's OpenBLAS, one thread per core.

The local pool's workers ignore SIGINT (Ctrl-C reaches the whole process group): the
batch itself handles it, terminating the workers (a running job is stopped, pending jobs
are cancelled) before the interrupt propagates, so that nothing prints a traceback or
waits on a worker. A SIGTERM to the batch (a scheduler's stop, ``timeout``) is handled
the same way by the CLI; a worker that gets one itself unwinds its job and exits.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import re
import signal
import threading
import time
from abc import ABC, abstractmethod
from collections import deque
from collections.abc import Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any

import numpy as np

from ..errors import InvalidConfig
from ..threads import limit_blas_threads
from .runner import JobOutcome, JobTask, crashed_outcome, execute
from .stages import warm_up

__all__ = ["BatchExecutor", "DaskCluster", "Inline", "LocalPool", "make_executor"]

#: Message of a job whose worker process died while running it alone.
CRASH_MESSAGE = (
    "worker process died while running this job (a crash, os._exit or out of memory); "
    "rerun with --retry-failed after fixing the cause"
)


#: Set in a pool worker once the parent has asked it to stop (see :func:`_on_sigterm`).
_stopping = False

#: How long a terminated worker may take to exit before it is killed [s].
TERMINATE_GRACE = 2.0


def _on_sigterm(signum: int, frame: object) -> None:
    """A worker asked to stop (the parent's terminate): unwind, so that the running job's
    ``finally`` removes its temporary folder. Later SIGTERMs are ignored: the pool's own
    thread terminates the workers again once it sees one of them gone, and a second
    SystemExit raised inside that ``finally`` would leave the folder behind."""
    global _stopping
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    _stopping = True
    raise SystemExit(128 + signum)


def _execute_in_worker(task: JobTask) -> JobOutcome:
    """:func:`~planner.batch.runner.execute` in a pool worker; a worker told to stop exits
    as soon as the job has unwound (the pool's loop would otherwise catch the SystemExit
    and wait for more work until it is killed)."""
    try:
        return execute(task)
    finally:
        if _stopping:
            os._exit(128 + signal.SIGTERM)


#: How often a pool worker looks whether its batch is still alive [s] (see
#: :func:`_watch_parent`).
PARENT_POLL = 0.25


def _watch_parent(parent: int) -> None:
    """Exit the worker at once when its batch process ``parent`` is gone (killed with
    SIGKILL, by a CI timeout or the OOM killer: nothing stops the workers then). A
    worker left behind would hold the output folder's lock and the batch's stdout and
    stderr for ever, blocked writing its result into a pipe nobody reads; every rerun
    would be refused. Its job's temporary folder is cleared by the rerun."""
    while True:
        time.sleep(PARENT_POLL)
        if os.getppid() != parent:
            os._exit(128 + signal.SIGKILL)


def _init_worker(robots: tuple[str | None, ...]) -> None:
    """Initializer of a pool worker: ignore SIGINT (see the module docstring), unwind on
    SIGTERM, exit with its batch (:func:`_watch_parent`), run BLAS on one thread, then
    load the robot models."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _on_sigterm)
    threading.Thread(
        target=_watch_parent, args=(os.getppid(),), name="cleanplan-parent-watch", daemon=True
    ).start()
    try:
        # the parent blocks both while it starts workers (_signals_held): unblock them
        # here; a SIGTERM already pending (the whole group stopped) arrives now
        signal.pthread_sigmask(signal.SIG_UNBLOCK, HELD_SIGNALS)
        limit_blas_threads(1)
        warm_up(robots)
    except SystemExit as stop:  # the pool would log the initializer's traceback
        os._exit(int(stop.code or 0))


#: Signals blocked while the pool forks its workers (see :func:`_signals_held`).
HELD_SIGNALS = frozenset({signal.SIGINT, signal.SIGTERM})


@contextlib.contextmanager
def _signals_held() -> Iterator[None]:
    """SIGINT and SIGTERM blocked in this thread (delivered when the block ends): a worker
    forked meanwhile starts with them blocked, until its initializer has installed its own
    handling (it would otherwise run the parent's, inherited with the fork)."""
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, HELD_SIGNALS)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


@contextlib.contextmanager
def _sigint_ignored() -> Iterator[None]:
    """SIGINT ignored while cleaning up after an interrupt (a second Ctrl-C must not
    leave workers behind); only possible in the main thread."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _stop(pool: ProcessPoolExecutor) -> None:
    """Stop ``pool`` now: cancel what has not started, terminate (then kill) every worker,
    including one running a job, and wait for the pool's thread to finish."""
    with _sigint_ignored():
        processes = list((getattr(pool, "_processes", None) or {}).values())
        for p in processes:
            with contextlib.suppress(OSError, ValueError, AttributeError):
                p.terminate()
        for p in processes:
            with contextlib.suppress(OSError, ValueError, AssertionError, AttributeError):
                p.join(TERMINATE_GRACE)
                if p.is_alive():
                    p.kill()
                    p.join(TERMINATE_GRACE)
        pool.shutdown(wait=True, cancel_futures=True)


class BatchExecutor(ABC):
    """Runs job tasks; see the module docstring."""

    #: Short name for messages ("local", "dask", "inline").
    name = "executor"

    @abstractmethod
    def run(self, tasks: Sequence[JobTask], robots: tuple[str | None, ...]) -> Iterator[JobOutcome]:
        """One outcome per task, in completion order.

        Args:
            tasks: the jobs to run.
            robots: robot files the jobs use (``None``: the bundled one), to load once per
                worker.
        """

    def describe(self) -> str:
        """One line for the progress output."""
        return self.name

    def open(self) -> None:  # noqa: B027 - most executors need no connection
        """Connect to what runs the jobs, before anything is written (raises
        :class:`~planner.errors.InvalidConfig` when it cannot)."""


class Inline(BatchExecutor):
    """Run jobs in this process, in order."""

    name = "inline"

    def run(self, tasks: Sequence[JobTask], robots: tuple[str | None, ...]) -> Iterator[JobOutcome]:
        warm_up(robots)
        for task in tasks:
            yield execute(task)


class LocalPool(BatchExecutor):
    """A local process pool; ``workers`` processes (default: ``os.cpu_count()``)."""

    name = "local"

    def __init__(self, workers: int | None = None) -> None:
        if workers is not None and (
            isinstance(workers, bool | np.bool_)
            or not isinstance(workers, int | np.integer)
            or workers < 1
        ):
            raise InvalidConfig(f"must be a whole number >= 1, got {workers!r}", field="workers")
        self.workers = int(workers) if workers else os.cpu_count() or 1

    def describe(self) -> str:
        return f"local pool, {self.workers} worker(s)"

    def _pool(self, n: int, robots: tuple[str | None, ...]) -> ProcessPoolExecutor:
        if multiprocessing.get_start_method() == "fork":
            # Forked workers inherit this process's loaded models: load them once here
            # instead of once per worker and again whenever a crash recreates the pool.
            warm_up(robots)
        return ProcessPoolExecutor(max_workers=n, initializer=_init_worker, initargs=(robots,))

    def run(self, tasks: Sequence[JobTask], robots: tuple[str | None, ...]) -> Iterator[JobOutcome]:
        pending = deque(tasks)
        n = max(1, min(self.workers, len(pending)))
        pool = self._pool(n, robots)
        running: dict[Future, JobTask] = {}
        finished = False
        try:
            while pending or running:
                # At most one task per worker is submitted, so that when the pool breaks
                # the tasks in `running` are exactly the ones that were on a worker.
                broken = False
                while pending and len(running) < n:
                    task = pending.popleft()
                    try:
                        with _signals_held():  # submit may start the workers
                            future = pool.submit(_execute_in_worker, task)
                        running[future] = task
                    except BrokenProcessPool:  # it broke since the last wait
                        pending.appendleft(task)
                        broken = True
                        break
                if not broken:
                    done, _ = wait(running, return_when=FIRST_COMPLETED)
                    broken = any(isinstance(f.exception(), BrokenProcessPool) for f in done)
                    if not broken:
                        for f in done:
                            yield _result(f, running.pop(f))
                        continue
                wait(running)  # a broken pool fails every remaining future promptly
                suspects = []
                for f, task in list(running.items()):
                    if isinstance(f.exception(), BrokenProcessPool):
                        suspects.append(task)
                    else:
                        yield _result(f, task)
                running.clear()
                pool.shutdown(wait=True, cancel_futures=True)
                for task in suspects:
                    yield (
                        self._alone(task, robots)
                        if len(suspects) > 1
                        else crashed_outcome(task, CRASH_MESSAGE)
                    )
                pool = self._pool(n, robots)
            finished = True
        finally:
            # an interrupt, or the caller stopped iterating: stop the running jobs too
            if finished:
                pool.shutdown(wait=True, cancel_futures=True)
            else:
                _stop(pool)

    def _alone(self, task: JobTask, robots: tuple[str | None, ...]) -> JobOutcome:
        """Run ``task`` in a pool of its own: tells a crashing job from its neighbours."""
        pool = self._pool(1, robots)
        finished = False
        try:
            with _signals_held():
                future = pool.submit(_execute_in_worker, task)
            wait([future])
            finished = True
            if isinstance(future.exception(), BrokenProcessPool):
                return crashed_outcome(task, CRASH_MESSAGE)
            return _result(future, task)
        finally:
            if finished:
                pool.shutdown(wait=True, cancel_futures=True)
            else:
                _stop(pool)


def _result(future: Future, task: JobTask) -> JobOutcome:
    exc = future.exception()
    if exc is not None:  # e.g. a task that cannot be pickled
        return crashed_outcome(task, f"internal error: {type(exc).__name__}: {exc}")
    return future.result()


#: A Dask scheduler address: PROTOCOL://HOST:PORT (tcp, tls, ws, wss, ucx, inproc).
SCHEDULER_ADDRESS = re.compile(r"^(tcp|tls|ws|wss|ucx|inproc)://[A-Za-z0-9._\-\[\]:]+:\d{1,5}$")
#: How long a batch waits for the scheduler to answer before it gives up (exit 2) [s].
#: A scheduler on the network answers in milliseconds; 5 s allows a slow link.
SCHEDULER_CONNECT_TIMEOUT = 5.0


class DaskCluster(BatchExecutor):
    """Jobs on a Dask distributed cluster.

    Args:
        scheduler: the scheduler's address (``tcp://HOST:PORT``), or an existing
            ``distributed.Client`` (not closed afterwards).
    """

    name = "dask"

    def __init__(self, scheduler: Any) -> None:
        if isinstance(scheduler, str) and not SCHEDULER_ADDRESS.match(scheduler):
            from ..errors import InvalidConfig

            raise InvalidConfig(
                f"expected a Dask scheduler address PROTOCOL://HOST:PORT "
                f"(e.g. tcp://scheduler-host:8786), got {scheduler!r}",
                field="scheduler",
            )
        self.scheduler = scheduler
        self._client: Any = None

    def open(self) -> None:
        """Connect to the scheduler (within :data:`SCHEDULER_CONNECT_TIMEOUT`).

        Raises:
            InvalidConfig: Dask is not installed, or no scheduler answers at the address.
        """
        if not isinstance(self.scheduler, str) or self._client is not None:
            return
        from ..errors import InvalidConfig

        try:
            from distributed import Client
        except ImportError:
            raise InvalidConfig(
                "--scheduler needs Dask: pip install 'cleanplan[dask]'", field="scheduler"
            ) from None
        import logging

        quiet = logging.getLogger("distributed")
        level = quiet.level
        quiet.setLevel(logging.CRITICAL)  # its connection retries are not the user's message
        try:
            self._client = Client(self.scheduler, timeout=SCHEDULER_CONNECT_TIMEOUT)
        except (OSError, TimeoutError, ValueError) as exc:
            reason = " ".join(str(exc).split()) or type(exc).__name__
            raise InvalidConfig(
                f"no Dask scheduler answers at {self.scheduler} within "
                f"{SCHEDULER_CONNECT_TIMEOUT:g} s ({reason[:200]})",
                field="scheduler",
            ) from None
        finally:
            quiet.setLevel(level)

    def describe(self) -> str:
        address = getattr(self.scheduler, "scheduler", None)
        return f"dask cluster {getattr(address, 'address', self.scheduler)}"

    def run(self, tasks: Sequence[JobTask], robots: tuple[str | None, ...]) -> Iterator[JobOutcome]:
        try:
            from distributed import as_completed
        except ImportError:
            from ..errors import InvalidConfig

            raise InvalidConfig(
                "--scheduler needs Dask: pip install 'cleanplan[dask]'", field="scheduler"
            ) from None
        from .dask_plugin import WarmUpPlugin

        own = isinstance(self.scheduler, str)
        if own:
            self.open()
        client = self._client if own else self.scheduler
        try:
            client.register_plugin(WarmUpPlugin(robots), name="cleanplan-warm-up")
            futures = {
                client.submit(execute, t, key=f"cleanplan-{t.job.id}-{t.hash[:12]}", pure=False): t
                for t in tasks
            }
            for future in as_completed(futures):
                task = futures[future]
                try:
                    outcome = future.result()
                except Exception as exc:  # noqa: BLE001 - a killed worker, a lost connection
                    outcome = crashed_outcome(task, f"dask: {type(exc).__name__}: {exc}")
                future.release()
                yield outcome
        finally:
            if own:
                client.close()
                self._client = None


def make_executor(
    executor: Any = None, workers: int | None = None, scheduler: Any = None
) -> BatchExecutor:
    """The executor for :func:`planner.batch.run`'s arguments.

    Args:
        executor: ``None`` (Dask when ``scheduler`` is given, else local), ``"local"``,
            ``"dask"``, ``"inline"``, or a :class:`BatchExecutor`.
        workers: local pool size (default: the number of cores).
        scheduler: Dask scheduler address or ``distributed.Client``.
    """
    if isinstance(executor, BatchExecutor):
        return executor
    if executor is None:
        executor = "dask" if scheduler is not None else "local"
    if executor == "local":
        return LocalPool(workers)
    if executor == "inline":
        return Inline()
    if executor == "dask":
        if scheduler is None:
            raise InvalidConfig(
                "the dask executor needs a scheduler address or a Client", field="scheduler"
            )
        return DaskCluster(scheduler)
    raise InvalidConfig(
        f"unknown executor {executor!r}; use 'local', 'dask', 'inline' or a BatchExecutor",
        field="executor",
    )
