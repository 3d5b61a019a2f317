"""Engines that map a function over units of work and give the results in order.

Why in order: campaigns must be deterministic whatever the number of workers
(the same report, the same counterexample, the same ledger rows), so results are
handed back in the order of their units even when they finish out of order.
Why bounded: a fleet audit streams thousands of units; only a few per worker are
in flight, so neither the units nor their results are ever all held in memory.
"""

from __future__ import annotations

import multiprocessing
import os
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import Future, ProcessPoolExecutor
from types import TracebackType
from typing import Protocol, TypeVar

from yamabico.errors import YamabicoError

T = TypeVar("T")
R = TypeVar("R")

# Units in flight per worker: enough to keep each busy while the caller reads
# results, few enough that a stream of units is never all submitted at once.
_AHEAD_PER_WORKER = 4


class Engine(Protocol):
    """What a campaign needs from whatever runs its units."""

    @property
    def workers(self) -> int:
        """How many units can run at once."""
        ...

    def map(self, fn: Callable[[T], R], units: Iterable[T]) -> Iterator[R]:
        """Run ``fn`` on every unit; yield the results in the units' order.

        ``fn`` and the units must be picklable (a module-level function and plain
        data) for every engine but the serial one. An exception raised by ``fn``
        is raised again here, at its unit's place in the order.
        """
        ...

    def close(self) -> None:
        """Release the workers."""
        ...

    def __enter__(self) -> Engine: ...

    def __exit__(
        self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None: ...


class SerialEngine:
    """Runs every unit in this process, one after the other (``--workers 1``)."""

    workers = 1

    def map(self, fn: Callable[[T], R], units: Iterable[T]) -> Iterator[R]:
        """Run ``fn`` on every unit, in order."""
        for unit in units:
            yield fn(unit)

    def close(self) -> None:
        """Nothing to release."""

    def __enter__(self) -> SerialEngine:
        return self

    def __exit__(
        self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()


class ProcessEngine:
    """Runs units on local worker processes (``--workers N``, N > 1).

    Workers are forked where the platform allows it, so they start in
    milliseconds with the parent's imports; elsewhere they are spawned.
    """

    def __init__(self, workers: int) -> None:
        if workers < 2:
            raise YamabicoError(f"a process engine needs at least 2 workers, not {workers}")
        self._workers = workers
        method = "fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn"
        self._pool = ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context(method))

    @property
    def workers(self) -> int:
        """How many worker processes run units."""
        return self._workers

    def map(self, fn: Callable[[T], R], units: Iterable[T]) -> Iterator[R]:
        """Run ``fn`` on the workers; yield results in the units' order."""
        ahead = self._workers * _AHEAD_PER_WORKER
        pending: deque[Future[R]] = deque()
        source = iter(units)
        try:
            for unit in source:
                pending.append(self._pool.submit(fn, unit))
                if len(pending) >= ahead:
                    yield pending.popleft().result()
            while pending:
                yield pending.popleft().result()
        finally:
            # A caller that stops early (first failure) does not wait for the rest.
            for future in pending:
                future.cancel()

    def close(self) -> None:
        """Stop the workers, dropping units not yet started."""
        self._pool.shutdown(wait=True, cancel_futures=True)

    def __enter__(self) -> ProcessEngine:
        return self

    def __exit__(
        self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()


def default_workers() -> int:
    """The machine's cores available to this process (``--workers`` default)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def open_engine(
    workers: int | None = None, *, cluster: str | None = None, units: int | None = None
) -> Engine:
    """The engine for ``--workers N`` / ``--cluster ADDRESS``.

    Serial for one worker, local processes for more (``None``: the machine's
    cores, but never more workers than ``units``, when the number of units is
    known: one log is audited in this process). With ``cluster``, a Dask
    cluster (:mod:`yamabico.fleet.cluster`; ``workers`` then sizes a ``local``
    cluster).
    """
    if workers is not None and workers < 1:
        raise YamabicoError(f"--workers must be at least 1, not {workers}")
    if cluster is not None:
        from yamabico.fleet.cluster import DaskEngine

        return DaskEngine(cluster, local_workers=workers)
    n = default_workers() if workers is None else workers
    if workers is None and units is not None:
        n = max(1, min(n, units))
    return SerialEngine() if n == 1 else ProcessEngine(n)
