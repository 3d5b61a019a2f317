"""The audit of many logs, one verdict at a time: in this process or on an engine.

``yamabico verify LOG...`` audits a fleet's logs (thousands a day) with
``--workers N`` (local processes) or ``--cluster ADDRESS`` (Dask); either way the
verdicts come back in the order of the logs (:mod:`yamabico.fleet`), each printed
as it arrives (a table, a JSON line with ``--jsonl``, an element of the ``logs``
list with ``--json``) and then dropped, so no more than a few reports per worker
are ever held. An unreadable log is an :class:`~yamabico.verify.Unreadable`
entry with its error, never the end of the batch.
"""

from __future__ import annotations

import functools
import json
import sys
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Any

import click
from rich.console import Console
from rich.markup import escape
from rich.progress import BarColumn, Progress, TaskID, TextColumn, TimeElapsedColumn

from yamabico.errors import YamabicoError
from yamabico.fleet import Engine
from yamabico.verify import Entry, Report, Unreadable, verify_log

#: ``audit(path, on_progress)``: one log's report; raises ``YamabicoError`` when unreadable.
Audit = Callable[[Path, Callable[[int], None] | None], Report]


def audit_path(
    path: Path,
    on_progress: Callable[[int], None] | None,
    *,
    window_ms: int,
    only: Iterable[str] | None,
) -> Report:
    """``verify``'s audit of one log (a module-level function: it travels to workers)."""
    return verify_log(path, window_ms=window_ms, only=only, on_progress=on_progress)


def audit_entry(audit: Audit, path: Path) -> Entry:
    """One log's entry, on whichever worker runs it: its report, or why there is none."""
    try:
        return audit(path, None)
    except YamabicoError as exc:
        return Unreadable(str(path), str(exc))


def audit_each(
    logs: Iterable[Path], audit: Audit, quiet: bool, engine: Engine | None = None
) -> Iterator[Entry]:
    """Each log's entry, in the logs' order; an unreadable log is an ``Unreadable``.

    Each unreadable log also gets its ``error:`` line on stderr. With no engine
    (or a serial one) the logs are audited here and, on a terminal and unless
    ``quiet``, a bar per log counts the events read; on a parallel engine,
    ``audit`` must be picklable and the bar counts logs.
    """
    err = Console(stderr=True)
    show_bar = not quiet and err.is_terminal
    if engine is not None and engine.workers > 1:
        with Progress(
            TextColumn("auditing on {task.fields[workers]} workers"),
            TextColumn("{task.completed:,.0f} logs"),
            TimeElapsedColumn(),
            console=err,
            transient=True,
            disable=not show_bar,
        ) as counter:
            task = counter.add_task("logs", total=None, workers=engine.workers)
            for done in engine.map(functools.partial(audit_entry, audit), logs):
                if isinstance(done, Unreadable):
                    click.echo(f"error: {done.error}", err=True)
                counter.advance(task)
                yield done
        return
    bar: Progress | None = None
    if show_bar:
        bar = events_bar(err)
        bar.start()
    try:
        for path in logs:
            show_progress = None
            if bar is not None:
                task = bar.add_task(escape(str(path)), total=None)

                def show_progress(n: int, task: TaskID = task) -> None:
                    assert bar is not None
                    bar.update(task, completed=n)

            try:
                entry: Entry = audit(path, show_progress)
            except YamabicoError as exc:
                click.echo(f"error: {exc}", err=True)
                entry = Unreadable(str(path), str(exc))
            yield entry
    finally:
        if bar is not None:
            bar.stop()


def events_bar(err: Console, *, disable: bool = False) -> Progress:
    """The bar of a log's audit: its path, and the events read so far."""
    return Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        TextColumn("{task.completed:,.0f} events"),
        TimeElapsedColumn(),
        console=err,
        transient=True,
        disable=disable,
    )


class JsonStream:
    """``--json`` / ``--jsonl`` written one entry at a time.

    ``--jsonl``: one JSON object per log, a line each, as each verdict arrives.
    ``--json``: the one object ``{"logs": [...], "ok": ...}`` of
    :func:`~yamabico.verify.to_json_obj`, written element by element (so the same
    parsed object, with ``ok`` after the list it sums up).
    """

    def __init__(self, lines: bool) -> None:
        self.lines = lines
        self.ok = True
        self._first = True

    def add(self, obj: dict[str, Any]) -> None:
        """Write one log's entry."""
        self.ok = self.ok and bool(obj["ok"])
        text = json.dumps(obj)
        if self.lines:
            click.echo(text)
        else:
            click.echo(('{"logs": [' if self._first else ", ") + text, nl=False)
        self._first = False
        sys.stdout.flush()

    def close(self) -> None:
        """End the object (``--json``); nothing to end for JSON lines."""
        if not self.lines:
            head = '{"logs": [' if self._first else ""
            click.echo(f'{head}], "ok": {json.dumps(self.ok)}}}')
            sys.stdout.flush()


__all__ = ["Audit", "JsonStream", "audit_each", "audit_entry", "audit_path"]
