"""The distributed engine: units of work on a Dask cluster (``--cluster ADDRESS``).

``ADDRESS`` is a running scheduler (``tcp://10.0.0.5:8786``, started with
``dask scheduler`` and ``dask worker tcp://10.0.0.5:8786 --nthreads 1`` on each
machine), or ``local`` / ``local:N``: a ``LocalCluster`` of N worker processes
(default: the machine's cores) started here, on 127.0.0.1 only, offline, and
stopped on :meth:`DaskEngine.close`. Why Dask rather than Ray is in docs/fleet.md.

The engine keeps the seam's two promises (:mod:`yamabico.fleet.engine`): the
results come back in the units' order, and only a few units per worker are in
flight, so a stream of thousands of logs is never all submitted at once.
``dask.distributed`` is imported only here, only when a cluster is asked for
(it takes two seconds to import), and is an optional dependency
(``pip install 'yamabico[fleet]'``).
"""

from __future__ import annotations

import itertools
import logging
import time
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from types import TracebackType
from typing import Any, TypeVar

from yamabico.errors import YamabicoError

T = TypeVar("T")
R = TypeVar("R")

#: Tasks in flight per worker thread (as for local processes).
AHEAD_PER_WORKER = 4
#: How long a Dask task should take [s]. A task costs the scheduler and the worker
#: a few milliseconds of their own, as much as auditing a short log, so short
#: units travel in runs of consecutive units, sized from the units done so far;
#: long units (a fuzz slice) go one a task (bench/bench_fleet.py measures both).
TASK_S = 0.25
MAX_UNITS_PER_TASK = 64
#: Seconds to wait for a scheduler before saying it cannot be reached.
CONNECT_TIMEOUT_S = 20
LOCAL = "local"


def is_local(address: str) -> bool:
    """Whether ``address`` asks for a cluster started here (``local`` or ``local:N``)."""
    return address == LOCAL or address.startswith(LOCAL + ":")


def local_size(address: str, default: int) -> int:
    """The workers of a ``local[:N]`` cluster: N, else ``default``."""
    if address == LOCAL:
        return default
    tail = address[len(LOCAL) + 1 :]
    if not tail.isdigit() or int(tail) < 1:
        raise YamabicoError(f"--cluster {address}: say local:N with N at least 1")
    return int(tail)


def _run_size(done: int, busy_s: float) -> int:
    """Units for the next task: one until some are done, then about ``TASK_S`` of them."""
    if done == 0 or busy_s <= 0:
        return 1
    return max(1, min(MAX_UNITS_PER_TASK, int(TASK_S * done / busy_s)))


def _apply(fn: Callable[[T], R], run: list[T]) -> tuple[list[tuple[bool, Any]], float]:
    """``fn`` on each unit of a run, on a worker, up to the first that raises; the time."""
    start = time.perf_counter()
    out: list[tuple[bool, Any]] = []
    for unit in run:
        try:
            out.append((True, fn(unit)))
        except Exception as exc:
            out.append((False, exc))
            break
    return out, time.perf_counter() - start


def _unpack(results: list[tuple[bool, Any]]) -> Iterator[Any]:
    for ok, value in results:
        if not ok:
            raise value
        yield value


class DaskEngine:
    """Runs units on the workers of a Dask cluster, results in the units' order."""

    def __init__(self, address: str, *, local_workers: int | None = None) -> None:
        try:
            from distributed import Client, LocalCluster
        except ImportError:
            raise YamabicoError(
                "--cluster needs dask.distributed: pip install 'yamabico[fleet]'"
            ) from None
        from yamabico.fleet.engine import default_workers

        self.address = address
        self._cluster: Any = None
        try:
            if is_local(address):
                n = local_size(address, local_workers or default_workers())
                self._cluster = LocalCluster(  # type: ignore[no-untyped-call]
                    n_workers=n,
                    threads_per_worker=1,  # Hypothesis is run one campaign per process
                    processes=True,
                    host="127.0.0.1",
                    dashboard_address=None,
                    # Not the nannies' warnings when workers are stopped at the end.
                    silence_logs=logging.ERROR,
                )
                self._client: Any = Client(self._cluster)  # type: ignore[no-untyped-call]
            else:
                self._client = Client(  # type: ignore[no-untyped-call]
                    address, timeout=CONNECT_TIMEOUT_S
                )
        except (OSError, TimeoutError, ValueError) as exc:
            self.close()
            raise YamabicoError(
                f"--cluster {address}: cannot reach the scheduler ({exc})"
            ) from None
        self._workers: int = max(1, sum(self._client.nthreads().values()))

    @property
    def workers(self) -> int:
        """How many worker threads the cluster has (when it was joined)."""
        n: int = self._workers
        return n

    @property
    def scheduler(self) -> str:
        """The scheduler's address (for a local cluster, the one it was given)."""
        return str(self._client.scheduler.address)

    def map(self, fn: Callable[[T], R], units: Iterable[T]) -> Iterator[R]:
        """Run ``fn`` on the cluster; yield results in the units' order.

        Consecutive short units go to a worker together (:data:`TASK_S`); a
        unit's exception is still raised at its own place in the order.
        """
        ahead = self._workers * AHEAD_PER_WORKER
        pending: deque[Any] = deque()
        done, busy_s = 0, 0.0  # units finished, and the worker time they took
        source = iter(units)

        def collect() -> list[tuple[bool, Any]]:
            nonlocal done, busy_s
            results, elapsed_s = pending.popleft().result()
            done, busy_s = done + len(results), busy_s + elapsed_s
            return results  # type: ignore[no-any-return]

        try:
            while True:
                size = _run_size(done, busy_s)
                run = list(itertools.islice(source, size))
                if not run:
                    break
                # pure=False: two equal units are two runs, not one cached result.
                pending.append(self._client.submit(_apply, fn, run, pure=False))
                if len(pending) >= ahead:
                    yield from _unpack(collect())
            while pending:
                yield from _unpack(collect())
        finally:
            for future in pending:
                future.cancel()

    def close(self) -> None:
        """Leave the cluster; stop it if it was started here."""
        client = getattr(self, "_client", None)
        if client is not None:
            client.close()
        if self._cluster is not None:
            self._cluster.close()
            self._cluster = None

    def __enter__(self) -> DaskEngine:
        return self

    def __exit__(
        self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()
