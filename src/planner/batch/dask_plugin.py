"""The Dask worker plugin that loads the robot models once per worker.

Imported only when a batch runs on a Dask cluster (it needs ``distributed``).
"""

from __future__ import annotations

from typing import Any

from distributed.diagnostics.plugin import WorkerPlugin

from .stages import warm_up

__all__ = ["WarmUpPlugin"]


class WarmUpPlugin(WorkerPlugin):
    """Calls :func:`planner.batch.stages.warm_up` when a worker starts or joins.

    Args:
        robots: robot files (``None``: the bundled one).
    """

    def __init__(self, robots: tuple[str | None, ...]) -> None:
        self.robots = tuple(robots)

    def setup(self, worker: Any) -> None:
        warm_up(self.robots)
