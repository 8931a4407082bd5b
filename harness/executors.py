"""Where runs execute: local threads (each run is its own ns-3 process) or a
Dask distributed cluster.  Both run :func:`execute_spec` and hand results
back to the caller, which stores them; workers need the project set up, not
a shared file system.
"""

from __future__ import annotations

import concurrent.futures as cf
import os
import time
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator

from .children import clean_stale_work_dirs, work_dir
from .simulate import STAGED_SPEC, SimulationError, run_simulation
from .store import write_json_atomic

#: (key, result or None, error or None, seconds)
Outcome = tuple[str, "dict[str, Any] | None", "dict[str, Any] | None", float]


def execute_spec(key: str, spec: dict[str, Any], timeout: float | None) -> Outcome:
    """Simulate one spec in a private temporary directory (worker side)."""
    start = time.perf_counter()
    with work_dir(key) as tmp:  # named for this process: the next start removes it if we are killed
        spec_path = tmp / STAGED_SPEC
        write_json_atomic(spec_path, spec)
        try:
            result = run_simulation(spec_path, tmp / "out" / "result.json", timeout=timeout,
                                    label=f"run {key}", workdir=tmp)
        except SimulationError as exc:
            error = {"message": str(exc), "returncode": exc.returncode, "stderr": exc.stderr,
                     "bad_spec": exc.bad_spec, "host": os.uname().nodename}
            return key, None, error, time.perf_counter() - start
    return key, result, None, time.perf_counter() - start


class LocalExecutor:
    """Runs on this machine, ``jobs`` at a time."""

    name = "local"

    def __init__(self, jobs: int | None = None):
        self.jobs = jobs or os.cpu_count() or 1
        clean_stale_work_dirs()  # left by a runner killed before it could remove them

    def run(self, tasks: Iterable[tuple[str, dict[str, Any]]], timeout: float | None) -> Iterator[Outcome]:
        pool = cf.ThreadPoolExecutor(max_workers=self.jobs, thread_name_prefix="vtopa-run")
        try:
            futures = [pool.submit(execute_spec, key, spec, timeout) for key, spec in tasks]
            for future in cf.as_completed(futures):
                yield future.result()
        finally:
            pool.shutdown(wait=False, cancel_futures=True)

    def describe(self) -> dict[str, Any]:
        return {"executor": self.name, "jobs": self.jobs}

    def close(self) -> None:
        pass


#: Where a LocalCluster's HTTP endpoints listen: the loopback, a free port.
LOOPBACK_HTTP = "127.0.0.1:0"


class DaskExecutor:
    """Runs on a Dask distributed cluster: ``scheduler`` is ``tcp://HOST:PORT``,
    or ``local`` / ``local:N`` for a LocalCluster of N worker processes."""

    name = "dask"

    def __init__(self, scheduler: str, jobs: int | None = None):
        from dask.distributed import Client, LocalCluster

        self.scheduler = scheduler
        self.cluster = None
        if scheduler.startswith("local"):
            workers = int(scheduler.split(":", 1)[1]) if ":" in scheduler else (jobs or os.cpu_count() or 1)
            # Scheduler, workers and their comms on the loopback only, no dashboard:
            # a LocalCluster has no authentication (docs/limits.md, "Exposure").
            # (dashboard_address=None alone still serves HTTP on 0.0.0.0:8787.)
            self.cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                        host="127.0.0.1", dashboard_address=LOOPBACK_HTTP,
                                        worker_dashboard_address=LOOPBACK_HTTP,
                                        scheduler_kwargs={"dashboard": False,
                                                          "dashboard_address": LOOPBACK_HTTP})
            self.client = Client(self.cluster)
        else:
            self.client = Client(scheduler, timeout="30s")

    def run(self, tasks: Iterable[tuple[str, dict[str, Any]]], timeout: float | None) -> Iterator[Outcome]:
        from dask.distributed import as_completed

        futures = [self.client.submit(execute_spec, key, spec, timeout, pure=False) for key, spec in tasks]
        try:
            for future in as_completed(futures):
                yield future.result()
        finally:
            for future in futures:
                future.cancel()

    def describe(self) -> dict[str, Any]:
        info = self.client.scheduler_info()
        return {"executor": self.name, "scheduler": self.scheduler, "workers": len(info.get("workers", {}))}

    def close(self) -> None:
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()


def make_executor(kind: str, jobs: int | None, scheduler: str | None) -> LocalExecutor | DaskExecutor:
    if kind == "local":
        return LocalExecutor(jobs)
    if kind == "dask":
        if not scheduler:
            raise ValueError("--executor dask needs --scheduler tcp://HOST:PORT (or 'local' for a LocalCluster)")
        return DaskExecutor(scheduler, jobs)
    raise ValueError(f"unknown executor {kind!r}; choose local or dask")
