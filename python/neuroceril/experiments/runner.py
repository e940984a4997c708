"""Independent runs as tasks: one after another, on a local Dask cluster, or on a real one.

The neural battery and the experiments built on it (capacity and seed sweeps) are many
independent runs of minutes each. :func:`run_tasks` takes a picklable function and the
items to apply it to and returns the results in the items' order, whichever way they
ran. With ``workers > 1`` it starts a local Dask cluster of that many single-threaded
worker processes; with ``cluster="tcp://host:8786"`` it uses the scheduler at that
address (start one with ``dask scheduler`` and workers with ``dask worker ADDRESS
--nthreads 1`` on each machine, each with neuroceril installed). A progress bar counts
finished tasks. A task that raises is retried (``retries``); a worker process that dies
takes its task with it, and the scheduler runs that task again on another worker (up to
Dask's ``distributed.scheduler.allowed-failures`` times, 3 by default). A scheduler that
does not answer within ``connect_timeout`` seconds (5 by default, not Dask's 30) raises
:class:`ClusterError` naming the address.

Why Dask: its scheduler and workers are pure Python (a wheel of a few MB, nothing to
build), a local cluster needs no setup, and the same client code reaches a cluster
started by hand, by dask-jobqueue (SLURM, PBS) or by dask-kubernetes. The tasks here
are coarse (seconds to minutes, kilobytes of arguments and results), so what Ray adds
-- a shared-memory object store and actors -- would not be used.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

__all__ = ["run_tasks", "ClusterError", "DEFAULT_CONNECT_TIMEOUT"]

DEFAULT_CONNECT_TIMEOUT = 5.0  # seconds
CONFIG_KEY = "neuroceril.connect-timeout"  # a Dask configuration key of our own


class ClusterError(RuntimeError):
    """No Dask scheduler answered at the address given; ``str`` says which and how long."""


T = TypeVar("T")
R = TypeVar("R")


def run_tasks(
    fn: Callable[[T], R],
    items: Sequence[T],
    *,
    workers: int = 1,
    cluster: str | None = None,
    desc: str = "tasks",
    progress: bool = True,
    retries: int = 2,
    connect_timeout: float | None = None,
) -> list[R]:
    """Apply `fn` to every item; return the results in item order.

    workers <= 1 and no `cluster`: in this process, in order. Otherwise as Dask tasks on
    a local cluster of `workers` processes, or on the scheduler at `cluster`, reached
    within `connect_timeout` seconds (None: the Dask configuration's
    ``neuroceril.connect-timeout``, else DEFAULT_CONNECT_TIMEOUT), or ClusterError. `fn`
    and the items must be picklable (a module-level function and plain data)."""
    from tqdm import tqdm

    if workers < 1:
        raise ValueError(f"workers must be at least 1, not {workers}")
    if cluster is None and workers == 1:
        bar = tqdm(items, desc=desc, unit="task", disable=not progress)
        return [fn(item) for item in bar]
    from dask.distributed import Client, LocalCluster, as_completed

    local = None
    if cluster is None:
        # One thread per worker: the engine is single-threaded per run, and each worker
        # holds its own machines. The nanny restarts a worker process that dies.
        os.environ.setdefault("OMP_NUM_THREADS", "1")
        local = LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            silence_logs=logging.ERROR,
        )
        client = Client(local)
    else:
        timeout = _connect_timeout(connect_timeout)
        try:
            client = Client(cluster, timeout=timeout)
        except ValueError as exc:  # not an address at all
            raise ClusterError(f"{cluster}: not a scheduler address ({exc})") from None
        except (OSError, TimeoutError) as exc:  # nothing answered
            raise ClusterError(
                f"{cluster}: no Dask scheduler answered within {timeout:g} s ({exc})"
            ) from None
    try:
        futures = [
            client.submit(fn, item, key=f"{desc}-{i}", pure=False, retries=retries)
            for i, item in enumerate(items)
        ]
        with tqdm(total=len(futures), desc=desc, unit="task", disable=not progress) as bar:
            for _ in as_completed(futures):
                bar.update(1)
        results: list[Any] = client.gather(futures)
        return results
    finally:
        client.close()
        if local is not None:
            local.close()


def _connect_timeout(given: float | None) -> float:
    """Seconds to wait for a scheduler: `given`, else the Dask configuration's
    ``neuroceril.connect-timeout`` (the command line's --cluster-timeout sets it; so does
    the environment variable DASK_NEUROCERIL__CONNECT_TIMEOUT), else
    DEFAULT_CONNECT_TIMEOUT."""
    if given is not None:
        return float(given)
    import dask
    from dask.utils import parse_timedelta

    configured = dask.config.get(CONFIG_KEY, DEFAULT_CONNECT_TIMEOUT)
    return float(parse_timedelta(configured, "s"))
