"""``yamabico info LOG``: what a recorded log holds, without auditing it.

Prints the run's metadata, whether the log is complete (and why not), its
virtual time span, the events by kind, the message counts per channel and the
processes it declares. A rich table on a terminal, plain text otherwise.
"""

from __future__ import annotations

import sys
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import click
from rich.console import Console
from rich.table import Table

from yamabico.cli.options import json_option, quiet_option
from yamabico.cli.textout import count, echo_json, seconds
from yamabico.trace import events as ev
from yamabico.trace.reader import LogReader, open_log


@dataclass(frozen=True)
class ProcessRow:
    """One process as its ``proc`` event declares it."""

    pu: str
    pid: int
    name: str
    priority: int
    program: str


@dataclass
class LogSummary:
    """Everything ``yamabico info`` shows about one log."""

    path: str
    metadata: dict[str, str]
    complete: bool
    problem: str | None
    events: int = 0
    by_kind: dict[str, int] = field(default_factory=dict)
    t_first_us: int | None = None
    t_last_us: int | None = None
    run_end_reason: str | None = None
    messages_sent: int = 0
    channels: dict[str, int] = field(default_factory=dict)
    processes: list[ProcessRow] = field(default_factory=list)


def summarize(log: LogReader) -> LogSummary:
    """Read the log once and gather its summary."""
    per_type: dict[type, int] = {}
    processes: list[ProcessRow] = []
    first: ev.Event | None = None
    last: ev.Event | None = None
    n = 0
    for event in log.events():
        if first is None:
            first = event
        last = event
        n += 1
        cls = type(event)
        per_type[cls] = per_type.get(cls, 0) + 1
        if cls is ev.Proc:
            assert isinstance(event, ev.Proc)
            processes.append(
                ProcessRow(event.pu, event.pid, event.name, event.priority, event.program)
            )
    # The contract's order of kinds, not the order of first appearance.
    by_kind = {kind: per_type[cls] for kind, cls in ev.KINDS.items() if cls in per_type}
    t_last = None if last is None else last.t
    reason = None
    if isinstance(last, ev.RunEnd):
        t_last, reason = max(last.t, last.t_end), last.reason
    return LogSummary(
        path=log.path,
        metadata=dict(log.metadata),
        complete=log.complete,
        problem=log.problem,
        events=n,
        by_kind=by_kind,
        t_first_us=None if first is None else first.t,
        t_last_us=t_last,
        run_end_reason=reason,
        messages_sent=per_type.get(ev.MsgSend, 0),
        channels=log.message_counts,
        processes=sorted(processes, key=lambda p: (p.pu, p.pid)),
    )


def _span(s: LogSummary) -> str:
    if s.t_first_us is None or s.t_last_us is None:
        return "-"
    length_us = s.t_last_us - s.t_first_us
    return f"{count(s.t_first_us)} .. {count(s.t_last_us)} us ({seconds(length_us)})"


def _facts(s: LogSummary) -> list[tuple[str, str]]:
    meta = s.metadata
    status = "yes" if s.complete else f"no: {s.problem}"
    if s.complete and s.run_end_reason is not None:
        status = f"yes (run_end: {s.run_end_reason})"
    extra = [(k, v) for k, v in meta.items() if k not in _KNOWN_KEYS]
    return [
        ("path", s.path),
        ("format", meta.get("format_version", "?")),
        ("scenario", meta.get("scenario", "?")),
        ("seed", meta.get("seed", "?")),
        ("yamabico", meta.get("yamabico_version", "?")),
        *extra,
        ("complete", status),
        ("time span", _span(s)),
        ("events", count(s.events)),
        ("messages", f"{count(s.messages_sent)} sent (msg_send)"),
        ("channels", ", ".join(f"{t} {count(n)}" for t, n in s.channels.items()) or "-"),
    ]


_KNOWN_KEYS = ("format_version", "scenario", "seed", "yamabico_version")


def render_plain(s: LogSummary) -> str:
    """The summary as plain text (for pipes and files)."""
    facts = _facts(s)
    width = max(10, *(len(key) for key, _ in facts))  # extras may be longer
    lines = [f"{key:<{width}} {value}".rstrip() for key, value in facts]
    lines.append("events by kind")
    lines += [f"  {kind:<12} {n:>10,}" for kind, n in s.by_kind.items()]
    lines.append(f"processes ({len(s.processes)})")
    if s.processes:
        lines.append(f"  {'pu':<10} {'pid':>3}  {'name':<12} {'priority':>8}  program")
        lines += [
            f"  {p.pu:<10} {p.pid:>3}  {p.name:<12} {p.priority:>8}  {p.program}"
            for p in s.processes
        ]
    return "\n".join(lines)


def render_rich(s: LogSummary, console: Console) -> None:
    """The summary as rich tables (for a terminal)."""
    facts = Table.grid(padding=(0, 2))
    facts.add_column(style="bold")
    facts.add_column()
    for key, value in _facts(s):
        style = "" if key != "complete" else "green" if s.complete else "red"
        facts.add_row(key, value, style=style)
    console.print(facts)
    kinds = Table(title="events by kind", title_justify="left")
    kinds.add_column("kind")
    kinds.add_column("count", justify="right")
    for kind, n in s.by_kind.items():
        kinds.add_row(kind, f"{n:,}")
    console.print(kinds)
    procs = Table(title=f"processes ({len(s.processes)})", title_justify="left")
    for name, justify in (
        ("pu", "left"),
        ("pid", "right"),
        ("name", "left"),
        ("priority", "right"),
        ("program", "left"),
    ):
        procs.add_column(name, justify=justify)  # type: ignore[arg-type]
    for p in s.processes:
        procs.add_row(p.pu, str(p.pid), p.name, str(p.priority), p.program)
    console.print(procs)


def summary_obj(s: LogSummary) -> dict[str, Any]:
    """``info --json``: the summary as one JSON object (shape in the README)."""
    return {
        "path": s.path,
        "metadata": dict(s.metadata),
        "complete": s.complete,
        "problem": s.problem,
        "run_end_reason": s.run_end_reason,
        "events": s.events,
        "by_kind": dict(s.by_kind),
        "t_first_us": s.t_first_us,
        "t_last_us": s.t_last_us,
        "messages_sent": s.messages_sent,
        "channels": dict(s.channels),
        "processes": [asdict(p) for p in s.processes],
    }


@click.command("info")
@click.argument("log", type=click.Path(path_type=Path))
@json_option
@quiet_option
def info(log: Path, as_json: bool, quiet: bool) -> None:
    """Summarise a recorded LOG: scenario, seed, completeness, time span, events, processes.

    \b
    Example:
      yamabico info logs/maze-s0.mcap
    """
    with open_log(log) as reader:
        summary = summarize(reader)
    for note in reader.notes:
        click.echo(f"note: {note}", err=True)
    if as_json:
        echo_json(summary_obj(summary))
        return
    if quiet:
        return
    console = Console(highlight=False)
    if console.is_terminal:
        render_rich(summary, console)
    else:
        click.echo(render_plain(summary))
    sys.stdout.flush()
