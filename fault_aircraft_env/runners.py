"""Where an evaluation's units of work run: worker processes on this machine, or Ray tasks
on a local instance or a cluster. The rows do not depend on which (tested): each unit builds
its own env and policy from the scenario's seed.

``run_in_pool`` and ``run_on_ray`` take ``fn`` (a picklable, module-level function of one
task), the units and their tasks, and ``collect(unit, result)``, called in this process as
each unit finishes. Ctrl-C stops either at once and re-raises.
"""

from __future__ import annotations

import functools
import multiprocessing
import os
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from typing import Any

__all__ = ["POOL_RETRIES", "WorkerLostError", "check_ray_address", "ray_each", "ray_init", "run_in_pool", "run_on_ray"]


# how often the tasks not yet collected are flown again in a new pool after a worker died
# (killed by the OOM killer or by hand): once covers a stray kill, and a task that kills its
# worker every time is not retried for ever
POOL_RETRIES = 2


class WorkerLostError(RuntimeError):
    """Worker processes kept dying: what was collected stays collected, the rest is named."""


def run_in_pool(fn, units: Sequence[Any], tasks: Sequence[Any], collect, workers: int) -> None:
    """The tasks on ``workers`` local processes, collected in order. A worker that dies (SIGKILL)
    breaks its pool: the tasks not yet collected are run again in a new one, up to
    ``POOL_RETRIES`` times, and everything collected before is kept."""
    done = 0
    for attempt in range(POOL_RETRIES + 1):
        # spawn, not fork: a parent that has started torch's (or numba's) thread pools hangs
        # forked children
        pool = ProcessPoolExecutor(
            max_workers=workers,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=_worker_init,
            initargs=(os.getpid(),),
        )
        try:
            for unit, result in zip(units[done:], pool.map(fn, tasks[done:], chunksize=1), strict=True):
                collect(unit, result)
                done += 1
        except KeyboardInterrupt:  # stop at once: leaving the pool's block waited for every running task
            _kill_pool(pool)
            raise
        except BrokenProcessPool:
            _kill_pool(pool)
            if attempt == POOL_RETRIES:
                raise WorkerLostError(
                    f"worker processes died {POOL_RETRIES + 1} times (killed, or out of memory?); "
                    f"{len(tasks) - done} of {len(tasks)} units were not run"
                ) from None
            continue
        pool.shutdown()
        return


def _kill_pool(pool: ProcessPoolExecutor) -> None:
    """End a process pool now: cancel what is queued and kill the workers mid-task."""
    procs = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in procs:
        proc.kill()
    for proc in procs:
        proc.join(timeout=5)


def _worker_init(parent_pid: int) -> None:
    """Start of each evaluation worker process.

    - BLAS and OpenMP pools get one thread: workers already run side by side, one per core,
      and SDRE's small Riccati solves ran 6.5x slower oversubscribed on a busy 2-core machine.
    - A watchdog thread ends the worker when its parent dies (even by SIGKILL, which runs no
      clean-up), instead of leaving it waiting forever for work.
    - Ctrl-C is the parent's to handle (it kills the pool): a terminal sends SIGINT to the
      whole process group, and each worker printed its own traceback.
    """
    import os
    import signal
    import threading

    _pin_blas()
    signal.signal(signal.SIGINT, signal.SIG_IGN)

    def watch() -> None:
        while True:
            if os.getppid() != parent_pid:
                os._exit(1)
            time.sleep(0.5)

    threading.Thread(target=watch, name="parent-watchdog", daemon=True).start()


def _pin_blas():
    """BLAS and OpenMP pools on one thread, numpy's and scipy's loaded first: threadpoolctl limits
    only the libraries loaded when it is called, and a worker whose main module did not import
    them (one started under pytest, or by ``python -m``) ran scipy's BLAS on every core, its
    sums split otherwise than the parent's (results differed in the last bits) and its cores
    oversubscribed."""
    import numpy  # noqa: F401
    import scipy.linalg  # noqa: F401
    from threadpoolctl import threadpool_limits

    return threadpool_limits(1)


def _pinned(fn, task):
    """A unit of work in a Ray worker: BLAS and OpenMP on one thread, as the process workers."""
    with _pin_blas():
        return fn(task)


def check_ray_address(address: str | None, timeout_s: float = 3.0) -> None:
    """A ValueError within ``timeout_s`` if nothing listens at a Ray ``address`` (``host:port``,
    ``ray://host:port``; ``auto`` and None are not probed): ``ray.init`` itself retries a dead
    address for minutes."""
    import socket
    from urllib.parse import urlsplit

    if not address or address in ("auto", "local"):
        return
    parts = urlsplit(address if "://" in address else f"ray://{address}")
    try:
        host, port = parts.hostname, parts.port or 6379
    except ValueError:
        raise ValueError(f"--address {address!r}: allowed is HOST:PORT (or ray://HOST:PORT)") from None
    if not host:
        raise ValueError(f"--address {address!r}: allowed is HOST:PORT (or ray://HOST:PORT)")
    try:
        socket.create_connection((host, port), timeout=timeout_s).close()
    except OSError as exc:
        raise ValueError(f"cannot reach a Ray cluster at {address}: {exc}") from None


def ray_init(address: str | None) -> bool:
    """Join the Ray cluster at ``address`` (or ``RAY_ADDRESS``), or start a local instance; True
    if this call started Ray (the caller then shuts it down). A local instance runs its workers
    at normal priority: Ray's default niceness of 15 starved them behind any other process on
    a small machine (a torch import slowed more than tenfold), and here the runs are the workload.
    ``RAY_worker_niceness`` in the environment still decides."""
    import ray

    if ray.is_initialized():
        return False
    address = address or os.environ.get("RAY_ADDRESS")
    check_ray_address(address)
    if not address:
        os.environ.setdefault("RAY_worker_niceness", "0")
    ray.init(address=address, include_dashboard=False, log_to_driver=False)
    return True


def ray_each(refs: Sequence[Any], handle: Callable[[int, Callable[[], Any]], None]) -> None:
    """Call ``handle(k, fetch)`` as each Ray task of ``refs`` finishes, ``k`` its position and
    ``fetch()`` its result (raising its error); Ctrl-C cancels every task, running ones too."""
    import ray

    index = {ref: k for k, ref in enumerate(refs)}
    pending = list(refs)
    try:
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            handle(index[ready[0]], functools.partial(ray.get, ready[0]))
    except KeyboardInterrupt:
        for ref in refs:
            ray.cancel(ref, force=True)
        raise


def run_on_ray(fn, units, tasks, collect, address: str | None) -> None:
    """Run the units as Ray tasks (one CPU each; retried if their worker dies), collecting each
    as it finishes; Ctrl-C cancels them all. Starts and stops a local Ray unless one is running."""
    import ray

    started = ray_init(address)
    try:
        remote = ray.remote(_pinned).options(
            num_cpus=1, max_retries=2, runtime_env={"env_vars": {"OMP_NUM_THREADS": "1", "NUMBA_NUM_THREADS": "1"}}
        )
        refs = [remote.remote(fn, task) for task in tasks]
        ray_each(refs, lambda k, fetch: collect(units[k], fetch()))
    finally:
        if started:
            ray.shutdown()
