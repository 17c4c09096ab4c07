"""Where the scheduler's tasks run: this machine's process pool (the default) or a Dask
cluster. Both hand the scheduler a ``concurrent.futures`` executor, and the scheduler maps
the same tasks onto either: a task is one stacked group or one run, it trains into the
shared run cache, and the run locks keep two workers off one run.

A Dask worker that dies mid-run loses nothing but the iterations since its run's last
checkpoint: the scheduler hands the task to another worker, the dead worker's locks died
with it, and the run resumes from its checkpoint to the same weights (a stacked group whose
runs were saved at different iterations is planned again, each part on its own).
"""
from __future__ import annotations

import os
import threading
import time
from concurrent.futures import Executor, ProcessPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass
from multiprocessing import get_context
from typing import Iterator


class Inline(Executor):
    """Tasks one after the other in this process (one job, or one task)."""

    def map(self, fn, *iterables, timeout=None, chunksize=1):
        return map(fn, *iterables)


def watch_parent(parent: int, every: float = 2.0) -> None:
    """Pool initializer: end this worker when its parent dies. A spawned worker would
    otherwise outlive a killed ``train`` and go on training, unseen (saves are atomic, so
    stopping it at any point leaves no half-written file)."""
    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(every)
        os._exit(1)
    threading.Thread(target=watch, daemon=True).start()


@dataclass(frozen=True)
class LocalPool:
    """``jobs`` spawned processes on this machine (one torch thread each)."""

    jobs: int = 1

    def workers(self) -> int:
        return self.jobs

    @contextmanager
    def open(self, tasks: int) -> Iterator[Executor]:
        if self.jobs <= 1 or tasks <= 1:
            yield Inline()
            return
        with ProcessPoolExecutor(max_workers=self.jobs, mp_context=get_context("spawn"),
                                 initializer=watch_parent, initargs=(os.getpid(),)) as pool:
            try:
                yield pool
            except BaseException:
                # stopped (a deadline, Ctrl-C): end the workers now instead of waiting for
                # their runs; every save is atomic, so none leaves half a file
                for proc in list((getattr(pool, "_processes", None) or {}).values()):
                    proc.terminate()
                pool.shutdown(wait=False, cancel_futures=True)
                raise


@dataclass(frozen=True)
class DaskCluster:
    """The workers of a running Dask scheduler at ``address`` (``tcp://host:8786``). Every
    worker must see the run cache at the same path (SKELREPRO_CACHE) and the data folder."""

    address: str

    @contextmanager
    def _client(self):
        try:
            from distributed import Client
        except ImportError:
            raise ValueError("--executor dask needs the cluster extra: "
                             "pip install -e '.[cluster]'") from None
        client = Client(self.address, timeout=30)
        try:
            yield client
        finally:
            client.close()

    def workers(self) -> int:
        """Tasks the cluster runs at once: its workers' threads."""
        with self._client() as client:
            return max(1, sum(w["nthreads"] for w in client.scheduler_info()["workers"].values()))

    @contextmanager
    def open(self, tasks: int) -> Iterator[Executor]:
        with self._client() as client:
            yield client.get_executor(pure=False)


def executor(name: str, jobs: int = 1, scheduler: str | None = None) -> LocalPool | DaskCluster:
    """The executor a command line names: ``local`` (``jobs`` processes) or ``dask``."""
    if name == "local":
        return LocalPool(jobs)
    if name == "dask":
        if not scheduler:
            raise ValueError("--executor dask needs --scheduler ADDRESS (tcp://host:8786)")
        return DaskCluster(scheduler)
    raise ValueError(f"unknown executor {name!r}; known: local, dask")
