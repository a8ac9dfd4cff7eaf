"""Where batch work runs: in this process, on ``--jobs N`` local processes, or on a Dask
distributed cluster (``--scheduler ADDRESS``). One function, one order of results.

Every task is a picklable top-level function applied to one picklable argument; results come
back in the order of the arguments whatever the executor, and each task is deterministic (one
onnxruntime thread each), so serial, local and cluster runs give identical results.
``on_done(index, result)`` is called as each task finishes (progress bars, incremental saves).

Dask is an optional dependency (``pip install 'ronin-inertial[cluster]'``); the cluster's
workers need the same package installed and the data at the same path (a shared file system).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from ronin_cli.errors import RoninError


@dataclass(frozen=True)
class Executor:
    """jobs: local processes (1 = in this process); scheduler: a Dask scheduler address
    (``tcp://host:8786``), or ``local:N`` for a throw-away LocalCluster of N workers."""

    jobs: int = 1
    scheduler: str | None = None

    def describe(self) -> str:
        if self.scheduler:
            return f"dask scheduler {self.scheduler}"
        return "serial" if self.jobs <= 1 else f"{self.jobs} local processes"


SERIAL = Executor()


def run_all(fn: Callable[[Any], Any], args: Sequence[Any], executor: Executor = SERIAL,
            on_done: Callable[[int, Any], None] | None = None) -> list[Any]:
    """``[fn(a) for a in args]`` on ``executor``; ``on_done(i, result)`` as each one finishes."""
    if not args:
        return []
    if executor.scheduler:
        return _dask(fn, args, executor.scheduler, on_done)
    if executor.jobs <= 1:
        out = []
        for i, a in enumerate(args):
            out.append(fn(a))
            if on_done is not None:
                on_done(i, out[-1])
        return out
    return _processes(fn, args, executor.jobs, on_done)


def _processes(fn, args, jobs: int, on_done) -> list[Any]:
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed

    results: list[Any] = [None] * len(args)
    # spawn: a fresh interpreter per worker (no forked onnxruntime thread pools)
    with ProcessPoolExecutor(max_workers=jobs, mp_context=multiprocessing.get_context("spawn")) as pool:
        futures = {pool.submit(fn, a): i for i, a in enumerate(args)}
        for future in as_completed(futures):
            i = futures[future]
            results[i] = future.result()
            if on_done is not None:
                on_done(i, results[i])
    return results


def _dask(fn, args, scheduler: str, on_done) -> list[Any]:
    try:
        from dask.distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise RoninError("--scheduler needs Dask distributed",
                         hint="pip install 'ronin-inertial[cluster]' (dask[distributed])") from None
    cluster = None
    if scheduler.startswith("local:"):
        try:
            workers = int(scheduler.split(":", 1)[1])
        except ValueError:
            raise RoninError(f"--scheduler {scheduler!r}: expected local:N (N workers)") from None
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               dashboard_address=None)
        client = Client(cluster)
    else:
        try:
            client = Client(scheduler, timeout="20s")
        except OSError as exc:
            raise RoninError(f"cannot reach the Dask scheduler at {scheduler} ({exc})",
                             hint="Start one with `dask scheduler` and workers with `dask worker ADDRESS`") from None
    try:
        futures = client.map(fn, list(args), pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        results: list[Any] = [None] * len(args)
        for future in as_completed(futures):
            i = index[future.key]
            results[i] = future.result()
            if on_done is not None:
                on_done(i, results[i])
        return results
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
