"""Where the runs of a sweep execute: threads, processes or a Dask cluster.

Each backend maps a picklable function over a list of tasks and yields the results as they
finish, in no fixed order; :mod:`ddmpc_rs.sweep` puts them in order.
"""

from __future__ import annotations

import concurrent.futures as cf
import importlib
import multiprocessing
import os
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures.process import BrokenProcessPool
from typing import Any, TypeVar

from . import _core

T = TypeVar("T")
R = TypeVar("R")

#: Times a processes pool whose worker died is started again before the sweep gives up.
MAX_POOL_RESTARTS = 3
#: Sweeps running longer than this show a progress bar [s].
PROGRESS_AFTER_S = 1.0


def default_workers() -> int:
    """One worker a core this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def on_threads(
    fn: Callable[[T], R],
    tasks: Sequence[T],
    workers: int,
    cancel: threading.Event | None = None,
) -> Iterator[R]:
    """``cancel`` is set when the iteration ends early (Ctrl-C, an error, a consumer that
    stops): ``fn`` watches it, so the running tasks stop within 50 ms instead of finishing."""
    # Threads run in parallel because the simulation releases the GIL.
    with cf.ThreadPoolExecutor(max_workers=workers, thread_name_prefix="ddmpc-sweep") as ex:
        futures = [ex.submit(fn, t) for t in tasks]
        try:
            for f in cf.as_completed(futures):
                yield f.result()
        finally:
            if cancel is not None:
                cancel.set()
            for f in futures:
                f.cancel()


def _process_context() -> multiprocessing.context.BaseContext:
    # Not fork: the parent may run threads (a Dask client, the caller's own). A fork server
    # that has imported the package starts workers in milliseconds; spawn where there is none.
    if "forkserver" in multiprocessing.get_all_start_methods():
        ctx = multiprocessing.get_context("forkserver")
        ctx.set_forkserver_preload(["ddmpc_rs"])
        return ctx
    return multiprocessing.get_context("spawn")


def on_processes(fn: Callable[[T], R], tasks: Sequence[T], workers: int) -> Iterator[R]:
    ctx = _process_context()
    pending = dict(enumerate(tasks))
    restarts = 0
    while pending:
        ex = cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx)
        futures = {ex.submit(fn, t): i for i, t in pending.items()}
        try:
            for f in cf.as_completed(futures):
                if isinstance(f.exception(), BrokenProcessPool):
                    break
                del pending[futures[f]]
                yield f.result()
        finally:
            for f in futures:
                f.cancel()
            ex.shutdown(wait=True, cancel_futures=True)
        # A worker died and took the pool with it: keep what finished, run the rest anew.
        for f, i in futures.items():
            if i in pending and f.done() and not f.cancelled() and f.exception() is None:
                del pending[i]
                yield f.result()
        if pending:
            restarts += 1
            if restarts > MAX_POOL_RESTARTS:
                raise _core.DdmpcError(
                    f"sweep: worker processes died and the pool was restarted "
                    f"{MAX_POOL_RESTARTS} times; {len(pending)} tasks left (a script that "
                    "starts them needs the `if __name__ == '__main__':` guard)"
                )


def on_dask(
    fn: Callable[[T], R],
    tasks: Sequence[T],
    workers: int,
    client: Any,
    connect_timeout: float = 5.0,
) -> Iterator[R]:
    """``client``: a ``distributed.Client``, a scheduler address (which must answer within
    ``connect_timeout`` seconds), or ``None`` for a ``LocalCluster`` of ``workers`` processes
    that lives as long as the sweep."""
    try:
        # A plain module object: Dask is an optional extra and ships no type hints.
        distributed: Any = importlib.import_module("distributed")
    except ImportError as e:
        raise ImportError("the 'dask' backend needs Dask: pip install 'ddmpc_rs[dask]'") from e
    owned: list[Any] = []
    if client is None:
        # A free port for the scheduler's web server: 8787 may belong to another cluster.
        cluster = distributed.LocalCluster(
            n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0"
        )
        client = distributed.Client(cluster)
        owned += [client, cluster]
    elif isinstance(client, str):
        address = client
        try:
            client = distributed.Client(address, timeout=connect_timeout)
        except (OSError, TimeoutError) as e:
            # Dask's own default waits 30 s, then raises deep from its comms layer
            raise _core.DdmpcError(
                f"sweep: no Dask scheduler answered at {address!r} within "
                f"{connect_timeout:g} s (connect_timeout): {e}"
            ) from None
        owned.append(client)
    token = f"ddmpc-sweep-{os.getpid()}-{time.time_ns()}"
    # The scheduler gives a task whose worker died to another worker.
    futures = [client.submit(fn, t, key=f"{token}-{i}", pure=False) for i, t in enumerate(tasks)]
    try:
        for f in distributed.as_completed(futures):
            yield f.result()
    finally:
        client.cancel(futures)
        for o in owned:
            o.close()


class Progress:
    """A one-line bar on stderr (a line every 10 s when stderr is not a terminal), shown once
    a sweep has run for :data:`PROGRESS_AFTER_S`."""

    def __init__(self, total: int, enabled: bool) -> None:
        self.total, self.enabled = total, enabled
        self.done = 0
        self.start = self.last = time.monotonic()
        self.tty = sys.stderr.isatty()
        self.shown = False

    def update(self, n: int) -> None:
        self.done += n
        now = time.monotonic()
        if not self.enabled or now - self.start < PROGRESS_AFTER_S:
            return
        if not self.tty and self.shown and now - self.last < 10.0 and self.done < self.total:
            return
        elapsed = now - self.start
        eta = elapsed * (self.total - self.done) / max(self.done, 1)
        filled = round(30 * self.done / self.total)
        bar = "#" * filled + "." * (30 - filled)
        line = f"[{bar}] {self.done}/{self.total} runs, {elapsed:.0f} s, about {eta:.0f} s left"
        print(("\r" if self.tty else "") + line, end="" if self.tty else "\n", file=sys.stderr)
        sys.stderr.flush()
        self.shown, self.last = True, now

    def close(self) -> None:
        if self.shown:
            lead = "\r" if self.tty else ""
            took = time.monotonic() - self.start
            print(f"{lead}ran {self.done} runs in {took:.1f} s" + " " * 30, file=sys.stderr)
