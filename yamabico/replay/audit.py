"""The verifier's side of a replay: the audit report and the process/message graph.

Discussion: :func:`yamabico.verify.verify` and :func:`yamabico.verify.build_graph`
each consume a whole iterable of events, so only one of them can consume the
replay's own pass. For a log *file* the other one runs in a second process
that reads the file by itself meanwhile (:class:`Background`): on a machine
with two cores it then costs (almost) no time of the replay. The results are
the same as in-process (both are pure functions of the events); if the second
process cannot start or fails, the work is done here after the pass.

The graph, when built from the replay's own pass, is fed only the kinds of
event it reads (:data:`GRAPH_KINDS`) and the pass's first and last events, for
the run's time span; the verifier is fed every event. The verifier and networkx
are imported on first use, so that the second process starts quickly.
"""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
import tempfile
from collections.abc import Iterable, Iterator
from itertools import chain
from typing import IO, TYPE_CHECKING, Any, Final, TypeVar, get_args

from yamabico.errors import YamabicoError
from yamabico.replay import collector
from yamabico.trace import events as ev
from yamabico.trace.events import Event
from yamabico.trace.reader import LogReader, open_log

if TYPE_CHECKING:
    import networkx as nx

    from yamabico.verify import Checker, Report

VERIFY: Final = "verify"
GRAPH: Final = "graph"
#: Both: the report and the graph, from one read of the log.
AUDIT: Final = "audit"
#: The module the second process runs (``python -m``).
WORKER: Final = "yamabico.replay.worker"

#: The kinds of event :func:`yamabico.verify.build_graph` reads (besides the first
#: and last event's time): processes, running time, messages and their latency.
GRAPH_KINDS: Final = frozenset({ev.Proc, ev.State, ev.MsgSend, ev.MsgReceive, ev.Fault, ev.RunEnd})
#: Every kind of event: what the verifier reads.
ALL_KINDS: Final = frozenset(get_args(Event))

T = TypeVar("T")


def until_failure(items: Iterable[T]) -> Iterator[T]:
    """The events (or batches of events) up to where the source fails (the replay's
    pass reports why)."""
    try:
        yield from items
    except YamabicoError:
        return


def _batches(log: LogReader) -> Iterator[list[Event]]:
    """The events of a log, a list per chunk, up to where it can be read."""
    return until_failure(log.event_batches())


def verify_file(path: str, window_ms: int) -> Report:
    """Audit a log file up to where it can be read."""
    from yamabico.verify import verify

    with open_log(path) as log, collector.paused():
        return verify(chain.from_iterable(_batches(log)), window_ms=window_ms)


def graph_file(path: str) -> nx.MultiDiGraph:
    """The process/message graph of a log file, up to where it can be read."""
    from yamabico.verify import build_graph

    with open_log(path) as log, collector.paused():
        return build_graph(chain.from_iterable(_batches(log)))


def audit_file(path: str, window_ms: int) -> tuple[Report, nx.MultiDiGraph]:
    """The report and the graph of a log file, up to where it can be read, in one pass.

    The same as :func:`verify_file` and :func:`graph_file`: the verifier's
    :class:`~yamabico.verify.Checker` takes the events chunk by chunk (as
    :func:`yamabico.verify.verify` feeds it) while the graph builder reads them.
    """
    from yamabico.verify import Checker, build_graph

    checker = Checker(window_ms=window_ms)
    with open_log(path) as log, collector.paused():
        g = build_graph(chain.from_iterable(_fed(checker, _batches(log))))
    report = checker.report()
    if not report.complete and report.problem is None:
        report.problem = "the log does not end with run_end"  # as verify() says it
    return report, g


def _fed(checker: Checker, batches: Iterable[list[Event]]) -> Iterator[list[Event]]:
    """Feed each batch to ``checker``; yield the events :func:`build_graph` reads of it."""
    first: Event | None = None
    last: Event | None = None
    kinds, kind_of = GRAPH_KINDS, type  # (locals: the filter runs for every event)
    for batch in batches:
        if not batch:
            continue
        checker.feed(batch)
        kept = [e for e in batch if kind_of(e) in kinds]
        if first is None:
            first = batch[0]
            if type(first) not in GRAPH_KINDS:
                kept.insert(0, first)  # the start of the run
        last = batch[-1]
        yield kept
    if last is not None and last is not first and type(last) not in GRAPH_KINDS:
        yield [last]  # the end of the run


def run_job(job: str, path: str, window_ms: int) -> Any:
    """Do one job of the second process: ``verify``, ``graph`` or ``audit`` (both)."""
    if job == VERIFY:
        return verify_file(path, window_ms)
    if job == GRAPH:
        return graph_file(path)
    if job == AUDIT:
        return audit_file(path, window_ms)
    raise ValueError(f"unknown audit job {job!r}")


class Background:
    """One job of :func:`run_job` running in a second process while the replay reads the log.

    The process is ``python -m yamabico.replay.worker JOB LOG WINDOW_MS``, which
    writes the pickled result to a temporary file. (``multiprocessing`` is not
    used: its "spawn" re-imports the caller's ``__main__``, which runs an
    unguarded script twice, and "fork" would copy the recording's threads.)
    """

    def __init__(self, job: str, path: str | os.PathLike[str], *, window_ms: int) -> None:
        self._args = (job, os.fspath(path), window_ms)
        self._out: IO[bytes] | None = None
        self._process: subprocess.Popen[bytes] | None = None
        argv = [sys.executable, "-m", WORKER, job, self._args[1], str(window_ms)]
        try:
            self._out = tempfile.TemporaryFile()  # noqa: SIM115 (closed by close())
            self._process = subprocess.Popen(
                argv, stdin=subprocess.DEVNULL, stdout=self._out, stderr=subprocess.DEVNULL
            )
        except OSError:
            self.close()

    def result(self) -> Any:
        """The job's result: from the second process, or computed here if it failed."""
        process, out = self._process, self._out
        try:
            if process is not None and out is not None and process.wait() == 0:
                out.seek(0)
                return pickle.load(out)  # written by our own child process
        except (OSError, EOFError, pickle.UnpicklingError):
            pass  # the worker died or wrote nothing usable: do the work here
        finally:
            self.close()
        return run_job(*self._args)

    def close(self) -> None:
        """Stop the second process if it still runs (the replay failed), drop its output."""
        if self._process is not None:
            if self._process.poll() is None:
                self._process.kill()
                self._process.wait()
            self._process = None
        if self._out is not None:
            self._out.close()
            self._out = None
