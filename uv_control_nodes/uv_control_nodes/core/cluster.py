"""A study's chunks on Dask: a ``LocalCluster`` this process starts and stops, or a user's.

Each chunk of rows is one task (``Client.map`` of
:func:`~uv_control_nodes.core.ensemble.run_chunk`, ``pure=False``); the rows come back as
their tasks finish (``as_completed``), and the caller writes them. Nothing here decides a
row's value: the table does not depend on the cluster.

References:
    Dask.distributed documentation: ``LocalCluster``, ``Client.map``, ``as_completed``.
"""

from __future__ import annotations

import logging
from collections.abc import Iterator
from contextlib import contextmanager
from functools import partial
from typing import Any

from uv_control_nodes.core.ensemble import Runner, run_chunk
from uv_control_nodes.core.study import Study
from uv_sim_node.core.errors import ConfigError

__all__ = ["dask_client", "dask_runner"]


@contextmanager
def dask_client(workers: int, scheduler: str = "", timeout: str = "10s") -> Iterator[Any]:
    """A Dask client: of a ``LocalCluster`` of ``workers`` processes, or of ``scheduler``.

    The local cluster has one thread per worker (the runs hold the GIL) and its dashboard on
    a free port; its workers load the cores and the compiled kernels (:func:`warm_up`) before
    the client is handed over; it is stopped when the block ends (Ctrl-C too).

    Args:
        workers: local worker processes (without ``scheduler``).
        scheduler: a running scheduler's address (``tcp://host:8786``), or "" for local.
        timeout: how long to try to reach ``scheduler`` (Dask's duration string).

    Raises:
        ConfigError: the scheduler cannot be reached (``--scheduler`` and the address).
    """
    from dask.distributed import Client, LocalCluster  # noqa: PLC0415 (only for parallel runs)

    if scheduler:
        try:
            client = Client(scheduler, timeout=timeout)
        except (OSError, TimeoutError) as exc:
            raise ConfigError("--scheduler", f"cannot connect: {exc}", scheduler) from None
        with client:
            yield client
        return
    cluster = LocalCluster(
        n_workers=workers,
        threads_per_worker=1,
        processes=True,
        dashboard_address=":0",  # a free port: 8787 may be another cluster's
        silence_logs=logging.ERROR,
        # A worker is one core's share: numba's threads over an open-loop chunk's vehicles
        # (simulation.advance_many) would put every worker on every core.
        env={"NUMBA_NUM_THREADS": "1"},
    )
    with cluster, Client(cluster) as client:
        client.run(warm_up)
        yield client


def warm_up() -> None:
    """Load the cores and numba's compiled kernels in a worker before its first task."""
    from uv_control_nodes.core import ensemble  # noqa: F401, PLC0415
    from uv_sim_node.core.simulation import warm_up as warm_kernels  # noqa: PLC0415

    warm_kernels()


def dask_runner(study: Study, client: Any) -> Runner:
    """Run the chunks as tasks on ``client``'s cluster, yielding each as it finishes."""
    from dask.distributed import as_completed  # noqa: PLC0415

    def run(parts: list[list[int]]) -> Iterator[list[dict[str, Any]]]:
        if not parts:
            return
        futures = client.map(partial(run_chunk, study), parts, pure=False)
        try:
            for future in as_completed(futures):
                yield future.result()
        finally:
            client.cancel(futures)

    return run
