"""Where the runs fly: in this process, on the local cores, or on a Dask cluster.

Each executor takes a batch of :class:`RunRequest` and yields their :class:`Outcome` as
they finish (any order; the campaign puts them back in order).  Runs are independent and
deterministic, so the three give the same records (tests/test_falsify_dask.py).
"""

from __future__ import annotations

import os
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Iterator, Sequence

from .evaluate import Outcome, RunRequest, evaluate


def available_cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


class SerialExecutor:
    workers = 1
    name = "serial"

    def run(self, requests: Sequence[RunRequest]) -> Iterator[Outcome]:
        for r in requests:
            yield evaluate(r)

    def close(self) -> None:
        pass


class LocalExecutor:
    """A process pool on the local cores (JSBSim is not thread safe: processes, not threads)."""

    name = "local"

    def __init__(self, workers: int = 0):
        self.workers = workers or available_cores()
        self._pool: ProcessPoolExecutor | None = None

    def run(self, requests: Sequence[RunRequest]) -> Iterator[Outcome]:
        if self._pool is None:
            self._pool = ProcessPoolExecutor(max_workers=self.workers)
        futures = [self._pool.submit(evaluate, r) for r in requests]
        try:
            for f in as_completed(futures):
                yield f.result()
        finally:
            for f in futures:
                f.cancel()

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(cancel_futures=True)
            self._pool = None


class DaskExecutor:
    """dask.distributed: a scheduler address (``tcp://HOST:PORT``) or a ``Client``."""

    name = "dask"

    def __init__(self, address: str | None = None, client=None):
        from distributed import Client

        self._own = client is None
        self.client = client if client is not None else Client(address, timeout="10s")
        info = self.client.scheduler_info()
        self.workers = max(1, sum(w.get("nthreads", 1) for w in info.get("workers", {}).values()))
        self.name = f"dask {self.client.scheduler.address}"

    def run(self, requests: Sequence[RunRequest]) -> Iterator[Outcome]:
        from distributed import as_completed as dask_completed

        # pure=False: the same request is a new run each time (a resumed campaign asks again
        # for what it never got); the keys stay unique
        futures = self.client.map(evaluate, list(requests), pure=False)
        try:
            for f in dask_completed(futures):
                yield f.result()
        finally:
            for f in futures:
                f.cancel()

    def close(self) -> None:
        if self._own:
            self.client.close()


def make_executor(jobs: int = 0, scheduler: str | None = None, client=None):
    if scheduler or client is not None:
        return DaskExecutor(scheduler, client)
    if jobs == 1:
        return SerialExecutor()
    return LocalExecutor(jobs)
