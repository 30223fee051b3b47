"""The Dask client that campaigns and the planner's parallel starts run on.

:func:`dask_client` yields a ``distributed.Client``: one given by the caller, one
connected to a running scheduler (``scheduler``, e.g. ``tcp://10.0.0.5:8786``; start
it with ``dask scheduler`` and workers with ``dask worker ADDRESS --nthreads 1``;
every worker needs drake-codesign installed), or one of a new ``LocalCluster`` on
loopback with one single-threaded worker process per core (``workers``). Local
worker processes get OMP, MKL and OpenBLAS limited to one thread. ``distributed``
is imported only when a client is asked for.
"""

from __future__ import annotations

import logging
import os
from contextlib import contextmanager

from drake_codesign.errors import InputError

#: Environment of each local worker process: numerical libraries single-threaded.
WORKER_ENVIRONMENT = {"OMP_NUM_THREADS": 1, "MKL_NUM_THREADS": 1, "OPENBLAS_NUM_THREADS": 1}
#: Seconds to wait for a scheduler given by address.
CONNECT_TIMEOUT_S = 10
#: Address of a local cluster's HTTP server (Dask starts one even without a dashboard):
#: loopback, a free port (the default 8787 may be taken by another cluster).
LOOPBACK_ANY_PORT = "127.0.0.1:0"


def default_workers() -> int:
    """One worker per core this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def check_workers(workers: int | None) -> None:
    """Raises InputError (``--workers``) unless ``workers`` is None or a whole number >= 1."""
    if workers is None:
        return
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise InputError("--workers", "", f"expected at least 1 worker, got {workers}")


@contextmanager
def dask_client(
    client=None,
    workers: int | None = None,
    scheduler: str | None = None,
    timeout: float | None = None,
):
    """Yields a Dask client: ``client`` itself, one connected to ``scheduler`` (waiting at
    most ``timeout`` s; None: :data:`CONNECT_TIMEOUT_S`), or one of a new LocalCluster
    with ``workers`` single-threaded worker processes (default: one per core); closes
    what it started.

    Raises:
        InputError: ``workers`` < 1, or no scheduler answers at ``scheduler``.
    """
    if client is not None:
        yield client
        return
    import dask
    from distributed import Client, LocalCluster

    if scheduler is not None:
        try:
            connected = Client(scheduler, timeout=timeout or CONNECT_TIMEOUT_S)
        except Exception as error:  # noqa: BLE001 - any failure to connect is the address's
            # (OSError, TimeoutError, ValueError for a bad address; distributed's own
            # AssertionError when its IO loop does not start within 10 s on a busy machine)
            raise InputError(
                "--scheduler", "", f"cannot connect to {scheduler}: {one_reason(error)}"
            ) from None
        try:
            yield connected
        finally:
            connected.close()
        return
    check_workers(workers)
    n_workers = default_workers() if workers is None else workers
    key = "distributed.nanny.pre-spawn-environ"
    environment = {**dask.config.get(key, {}), **WORKER_ENVIRONMENT}
    with dask.config.set({key: environment}):
        cluster = LocalCluster(
            n_workers=n_workers,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            scheduler_port=0,
            dashboard_address=LOOPBACK_ANY_PORT,  # its HTTP server: never a fixed port
            silence_logs=logging.WARNING,
        )
    try:
        local = Client(cluster)
        try:
            yield local
        finally:
            local.close()
    finally:
        cluster.close()


def one_reason(error: BaseException) -> str:
    """The first line of an exception's message (or its type)."""
    text = str(error).strip().splitlines()
    return text[0] if text else type(error).__name__


def quiet_dask_logs() -> None:
    """Dask's own INFO messages (cluster start-up, connections) off the console's stderr:
    distributed gives its loggers levels when imported, so each one is set here."""
    import distributed  # noqa: F401

    for name in list(logging.root.manager.loggerDict):
        if name == "distributed" or name.startswith("distributed."):
            logging.getLogger(name).setLevel(logging.WARNING)


def check_cluster_options(workers: int | None, scheduler: str | None) -> None:
    """Checks ``--workers`` / ``--scheduler`` before any work: the worker count, and that a
    scheduler answers at the address (a connection opened and closed).

    Raises:
        InputError: ``workers`` < 1, or no scheduler answers at ``scheduler``.
    """
    check_workers(workers)
    if scheduler is not None:
        quiet_dask_logs()
        with dask_client(scheduler=scheduler):
            pass
    elif workers is not None:
        quiet_dask_logs()
