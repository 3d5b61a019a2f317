"""The verifier's side of a replay: the audit report and the process/message graph.

Discussion: :func:`yamabico.verify.verify` and :func:`yamabico.verify.build_graph`
each consume a whole iterable of events, so only one of them can consume the
replay's own pass. For a log *file* the other one runs in a second process
that reads the file by itself meanwhile (:class:`Background`): on a machine
with two cores it then costs (almost) no time of the replay. The results are
the same as in-process (both are pure functions of the events); if the second
process cannot start or fails, the work is done here after the pass.
"""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
import tempfile
from collections.abc import Iterable, Iterator
from typing import IO, Any, Final

import networkx as nx

from yamabico.errors import YamabicoError
from yamabico.trace.events import Event
from yamabico.trace.reader import open_log
from yamabico.verify import Report, build_graph, verify

VERIFY: Final = "verify"
GRAPH: Final = "graph"
#: The module the second process runs (``python -m``).
WORKER: Final = "yamabico.replay.worker"


def until_failure(events: Iterable[Event]) -> Iterator[Event]:
    """The events up to where the source fails (the replay's pass reports why)."""
    try:
        yield from events
    except YamabicoError:
        return


def verify_file(path: str, window_ms: int) -> Report:
    """Audit a log file up to where it can be read."""
    with open_log(path) as log:
        return verify(until_failure(log.events()), window_ms=window_ms)


def graph_file(path: str) -> nx.MultiDiGraph:
    """The process/message graph of a log file, up to where it can be read."""
    with open_log(path) as log:
        return build_graph(until_failure(log.events()))


def run_job(job: str, path: str, window_ms: int) -> Any:
    """Do one job of the second process: ``verify`` or ``graph``."""
    if job == VERIFY:
        return verify_file(path, window_ms)
    if job == GRAPH:
        return graph_file(path)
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
