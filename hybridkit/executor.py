"""One interface for independent runs: local processes or a Dask cluster.

Every sweep (Table 3, the slope sweep's branches, basin maps) hands its tasks to an
:class:`Executor`: ``executor.map(fn, items, progress=...)`` returns ``[fn(item) for item in
items]`` in order. ``fn`` must be a picklable top-level function and each item small (paths and
numbers; the worker rebuilds and caches the model). :class:`LocalExecutor` uses a process pool
on this machine; :class:`DaskExecutor` sends the tasks to a ``dask.distributed`` scheduler, whose
workers need hybridkit installed and the same paths (gait files, controller specs and their
modules) readable, e.g. on a shared filesystem. :func:`make_executor` picks one from the command
line's ``--scheduler`` and ``--workers``.
"""

from __future__ import annotations

import os
import socket
import threading
from collections.abc import Callable, Hashable, Iterable
from concurrent.futures import ProcessPoolExecutor, as_completed

from .errors import HybridkitError

__all__ = [
    "DaskExecutor",
    "Executor",
    "LocalExecutor",
    "SchedulerError",
    "make_executor",
    "worker_cache",
]

CONNECT_TIMEOUT_S = 10.0
"""How long :class:`DaskExecutor` waits for the scheduler before giving up."""


_LOCAL = threading.local()


def worker_cache(key: Hashable, build: Callable):
    """``build()``, computed once per worker process and thread (models and controllers hold
    mutable buffers, so threads of one Dask worker each get their own)."""
    cache = _LOCAL.__dict__.setdefault("cache", {})
    if key not in cache:
        cache[key] = build()
    return cache[key]


class SchedulerError(HybridkitError):
    """A Dask scheduler that cannot be used (unreachable, or ``distributed`` not installed)."""


class Executor:
    """Base class: ``map`` in order, with throttled progress; a context manager."""

    def map(self, fn: Callable, items: Iterable, *, progress: Callable[[str], None] | None = None,
            label: str = "runs") -> list:
        """``[fn(item) for item in items]``, run in parallel; ``progress`` gets
        ``"<label>: done/total"`` at most twenty times (and at the end). A task's exception is
        re-raised."""
        items = list(items)
        results = [None] * len(items)
        every = max(1, -(-len(items) // 20))
        for done, (index, value) in enumerate(self._unordered(fn, items), start=1):
            results[index] = value
            if progress and (done % every == 0 or done == len(items)):
                progress(f"{label}: {done}/{len(items)}")
        return results

    def _unordered(self, fn, items):
        """Yield (index, fn(items[index])) as the runs finish."""
        raise NotImplementedError

    def close(self) -> None:
        """Release workers or the connection."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class LocalExecutor(Executor):
    """A process pool of ``workers`` processes (default: all cores); 1 runs in this process."""

    def __init__(self, workers: int | None = None):
        if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)
                                    or workers < 1):
            raise ValueError(f"workers: expected a positive integer or None, got {workers!r}")
        self.workers = workers or os.cpu_count() or 1
        self._pool = ProcessPoolExecutor(self.workers) if self.workers > 1 else None

    def _unordered(self, fn, items):
        if self._pool is None:
            yield from ((i, fn(item)) for i, item in enumerate(items))
            return
        futures = {self._pool.submit(fn, item): i for i, item in enumerate(items)}
        for future in as_completed(futures):
            yield futures[future], future.result()

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(cancel_futures=True)

    def __repr__(self):
        return f"LocalExecutor(workers={self.workers})"


class DaskExecutor(Executor):
    """Tasks go to the ``dask.distributed`` scheduler at ``address`` (e.g. tcp://host:8786).

    Raises :class:`SchedulerError` when ``distributed`` is missing or the scheduler does not
    answer within ``timeout`` seconds.
    """

    def __init__(self, address: str, *, timeout: float = CONNECT_TIMEOUT_S):
        _probe(address, timeout)
        try:
            from distributed import Client
        except ImportError:
            raise SchedulerError("--scheduler needs the 'distributed' package: "
                                 "pip install 'hybridkit[dask]'") from None
        self.address = address
        try:
            self._client = Client(address, timeout=timeout, set_as_default=False)
        except (OSError, TimeoutError, ValueError) as exc:
            reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise SchedulerError(f"cannot reach the Dask scheduler at {address} within "
                                 f"{timeout:g} s ({reason})") from None

    def _unordered(self, fn, items):
        from distributed import as_completed as dask_completed
        futures = self._client.map(fn, items, pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        for future in dask_completed(futures, loop=self._client.loop):
            yield index[future.key], future.result()

    def close(self) -> None:
        self._client.close()

    def __repr__(self):
        return f"DaskExecutor({self.address!r})"


def _probe(address: str, timeout: float) -> None:
    """Fail fast on a tcp address nobody listens at (the Client would retry until timeout)."""
    scheme, sep, rest = address.rpartition("://")
    if sep and scheme != "tcp":
        return
    host, _, port = rest.rpartition(":")
    if not host or not port.isdigit():
        raise SchedulerError(f"{address}: expected a scheduler address tcp://HOST:PORT")
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=timeout).close()
    except OSError as exc:
        raise SchedulerError(f"cannot reach the Dask scheduler at {address} "
                             f"({exc.strerror or exc})") from None


def make_executor(scheduler: str | None = None, workers: int | None = None) -> Executor:
    """:class:`DaskExecutor` at ``scheduler`` if given, else :class:`LocalExecutor`."""
    return DaskExecutor(scheduler) if scheduler else LocalExecutor(workers)
