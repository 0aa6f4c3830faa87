"""Where a study's tasks run: locally in Rust on every core, on any
:class:`concurrent.futures.Executor`, or on a Dask cluster (a ``dask.distributed.Client`` or its
``get_executor()``). Tasks are plain data (:mod:`._tasks`); whatever runs them, the rows are the
same, because each run depends only on its task's data and its index.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from concurrent.futures import Executor, as_completed

from ._tasks import run_task

#: Runs per task when the tasks go to an executor: enough to amortise sending the configuration
#: and the controller, few enough to balance the workers and advance the progress bar.
CHUNK = 8
#: Runs per Rust batch on the local executor (each batch uses every core; the time series of a
#: batch are in memory at once, about 3 MB per 10 s run at 1 kHz).
LOCAL_CHUNK = 32

DASK_MISSING = (
    'a Dask scheduler needs dask.distributed: pip install "excavator[dask]" '
    "(or pip install 'dask[distributed]')"
)


def _dask_executor(executor) -> Executor | None:
    """The ``concurrent.futures`` face of a ``dask.distributed.Client``, or ``None`` if
    ``executor`` is not one. Its tasks are not pure: Dask would otherwise key a task by its
    arguments, and a study identical to one whose results the cluster still holds would get
    those back (with their ``wall_time_s``) instead of running."""
    module = type(executor).__module__ or ""
    if module.split(".")[0] == "distributed" and hasattr(executor, "get_executor"):
        return executor.get_executor(pure=False)
    return None


def connect(address: str):
    """A ``dask.distributed.Client`` on the scheduler at ``address`` (``tcp://host:port``).

    Raises ``ImportError`` saying what to install when Dask is missing."""
    try:
        from dask.distributed import Client
    except ImportError as e:  # pragma: no cover - exercised only without the extra
        raise ImportError(DASK_MISSING) from e
    return Client(address)


def execute(
    tasks: list[dict], executor, on_done: Callable[[int], None] | None = None
) -> Iterator[dict]:
    """The results of ``tasks`` (in any order; each carries its rows' indices). ``executor``:
    ``None`` runs each task here, in Rust, on every core; otherwise a
    ``concurrent.futures.Executor`` or a ``dask.distributed.Client``, each task on one core."""
    if executor is None:
        for task in tasks:
            out = run_task({**task, "threads": 0})
            if on_done is not None:
                on_done(len(task["indices"]))
            yield out
        return
    pool = _dask_executor(executor) or executor
    if not isinstance(pool, Executor):
        raise TypeError(
            "executor must be None (local, every core), a concurrent.futures.Executor or a "
            f"dask.distributed.Client, got {type(executor).__name__}"
        )
    # One core per task: the executor's workers are the parallelism.
    futures = {pool.submit(run_task, {**task, "threads": 1}): task for task in tasks}
    for future in as_completed(futures):
        out = future.result()
        if on_done is not None:
            on_done(len(futures[future]["indices"]))
        yield out


def default_chunk(executor) -> int:
    return LOCAL_CHUNK if executor is None else CHUNK


def cores() -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
