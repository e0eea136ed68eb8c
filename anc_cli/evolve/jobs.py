"""Whole jobs on a Dask cluster: the learning jobs of ``anc serve --learn``, each one
function call run on one worker, never in the process that plays games.

:class:`JobCluster` is a local cluster of worker processes (``distributed.LocalCluster``
on 127.0.0.1, each worker at a lower CPU priority so that the games beside them keep their
60 Hz) or a client of a running scheduler (``--scheduler ADDR``, with ``anc evolve``'s TLS
options). A job is submitted with retries: a worker lost mid-job has its job run again
elsewhere (a job that resumes from its checkpoint gives the same bits).
"""

from __future__ import annotations

import importlib
import logging
import os
from collections.abc import Callable
from concurrent.futures import Future as ConcurrentFuture
from typing import Any

from distributed import Client, LocalCluster
from distributed.diagnostics.plugin import WorkerPlugin

from anc_cli.evolve.cluster import connect
from anc_cli.evolve.driver import NO_TLS, TlsFiles

JOB_RETRIES = 3  # a job whose worker died is run again, up to this many times
LEARN_NICENESS = 19  # the learning workers' CPU priority below the games (os.nice): the
# lowest, so that the games keep their 60 Hz beside busy workers (at 10, 8 games beside 2 busy
# workers had a tick interval p99 of 25.7 ms: bench/learn.py --at-once 8)


class JobWorker(WorkerPlugin):
    """Readies each worker process when it starts: its CPU priority lowered (``os.nice``)
    and the modules its jobs need imported (a first job does not wait for them)."""

    name = "anc-job-worker"

    def __init__(self, increment: int, modules: tuple[str, ...] = ()) -> None:
        self.increment, self.modules = increment, modules

    def setup(self, worker) -> None:
        try:
            os.nice(self.increment)
        except OSError:  # (a platform that refuses: the worker runs at the games' priority)
            pass
        for module in self.modules:
            importlib.import_module(module)


class JobCluster:
    """Where jobs run: ``workers`` local worker processes (one thread each, ``modules``
    imported as each starts), or the scheduler at ``scheduler``. ClusterError (one line)
    when it cannot be reached."""

    def __init__(self, workers: int = 2, scheduler: str | None = None,
                 tls: TlsFiles = NO_TLS, niceness: int = LEARN_NICENESS,
                 modules: tuple[str, ...] = ()) -> None:
        self._cluster: LocalCluster | None = None
        if scheduler is None:
            self._cluster = LocalCluster(n_workers=max(1, workers), threads_per_worker=1,
                                         processes=True, host="127.0.0.1",
                                         dashboard_address=None,
                                         silence_logs=logging.ERROR)
            self.client = Client(self._cluster, set_as_default=False)
            self.client.register_plugin(JobWorker(niceness, modules))
        else:
            self.client = connect(scheduler, tls=tls)

    @property
    def workers(self) -> int:
        """The workers the cluster has now."""
        return len(self.client.scheduler_info().get("workers", {}))

    def submit(self, fn: Callable[..., Any], *args: Any, key: str) -> ConcurrentFuture:
        """Run ``fn(*args)`` on a worker (retried where its worker dies); a
        ``concurrent.futures.Future`` of its result, done in a Dask thread."""
        future = self.client.submit(fn, *args, key=key, pure=False, retries=JOB_RETRIES)
        done: ConcurrentFuture = ConcurrentFuture()

        def settle(finished) -> None:
            try:
                done.set_result(finished.result())
            except BaseException as err:  # (the job's own error, or the cluster's)
                done.set_exception(err)

        future.add_done_callback(settle)
        done.dask_future = future  # kept alive while the job runs (a released one is cancelled)
        return done

    def close(self) -> None:
        try:
            self.client.close()
        finally:
            if self._cluster is not None:
                self._cluster.close()

    def __enter__(self) -> JobCluster:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
