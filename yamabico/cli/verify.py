"""``yamabico verify LOG...`` audits logs against the paper's rules; ``yamabico graph``
writes a log's process/message graph.

``verify`` audits every readable log of the batch; an unreadable one (not a
yamabico log, missing) is an entry of its own, with its error, in the table, the
JSON and the JUnit report. Exit codes: 2 when any log was unreadable (or an
unknown invariant id, a bad output path), else 1 when some invariant failed (an
incomplete log fails ``log-complete``), else 0.
"""

from __future__ import annotations

import functools
import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import click
from rich.console import Console
from rich.markup import escape
from rich.progress import TaskID
from rich.table import Table

from yamabico.cli.audits import JsonStream, audit_each, audit_path, events_bar
from yamabico.cli.options import (
    cluster_option,
    force_option,
    json_option,
    quiet_option,
    workers_option,
)
from yamabico.cli.textout import count, echo_json, percent, show, show_with
from yamabico.cli.timing import render as render_timing
from yamabico.errors import YamabicoError
from yamabico.fleet import Engine, open_engine
from yamabico.outputs import check_output, write_bytes
from yamabico.timing import TimingReport, timing_log
from yamabico.trace.reader import open_log
from yamabico.verify import (
    IDS,
    Entry,
    Report,
    Unreadable,
    build_graph,
    to_junit,
    write_graph,
)
from yamabico.verify.graph import SUFFIXES, check_suffix
from yamabico.verify.invariants import parse_only

EXIT_FAILED = 1
EXIT_UNREADABLE = 2


def verdict(report: Report) -> str:
    """The last line of a log's audit (markup)."""
    if not report.ok:
        return f"[bold red]{len(report.failed)} invariant(s) failed:[/] {', '.join(report.failed)}"
    if len(report.invariants) < len(IDS):
        return (
            f"[green]all selected invariants hold[/] "
            f"({len(report.invariants)} of {len(IDS)} checked)"
        )
    return "[green]all invariants hold[/]"


if TYPE_CHECKING:
    from yamabico.props import Property
    from yamabico.props import Report as PropsReport


def _mentions_properties(path: Path) -> bool:
    """Whether the log's scenario may carry ``[[properties]]`` (a cheap look: the
    property language is imported only for a log that may need it)."""
    try:
        with open_log(path) as log:
            text = log.scenario_text
    except YamabicoError:
        return False  # unreadable: its entry says so (the audit of the batch goes on)
    return bool(text and "properties" in text)


def _render(report: Report, console: Console, props: PropsReport | None = None) -> None:
    for item in _table(report, props):
        console.print(item)


def _table(report: Report, props: PropsReport | None = None) -> list[Any]:
    table = Table(
        title=f"{escape(report.path)}: {count(report.events)} events"
        + ("" if report.complete else f" (incomplete: {escape(report.problem or '?')})"),
        title_justify="left",
    )
    table.add_column("invariant")
    table.add_column("result")
    table.add_column("violations", justify="right")
    table.add_column("first counterexample")
    for r in report.invariants:
        first = r.violations[0] if r.violations else None
        example = ""
        if first is not None:
            who = first.pu if first.pid is None else f"{first.pu}/{first.pid}"
            example = f"seq {first.seq}, t={count(first.t)} us, {who}: {first.message}"
        table.add_row(
            r.id,
            "[green]pass[/]" if r.ok else "[bold red]FAIL[/]",
            count(r.count),
            escape(example),
        )
    if props is not None and props.results:
        table.columns[0].header = "invariant / property"
        table.add_section()
    for p in props.results if props is not None else []:
        w = p.violations[0] if p.violations else None
        result = {"pass": "[green]pass[/]", "vacuous": "[yellow]vacuous[/]"}.get(
            p.verdict, "[bold red]FAIL[/]"
        )
        table.add_row(escape(p.id), result, count(p.count), escape(str(w or "")))
    out: list[Any] = [table]
    occ = next((r for r in report.invariants if r.id == "occupancy-under-100"), None)
    if occ is not None:
        for pu in occ.details.get("pus", []):
            peak = pu["peak_window"]
            shares = ", ".join(f"{p['name']} {percent(p['share'])}" for p in pu["processes"])
            out.append(
                f"  occupancy {escape(pu['pu'])}: {percent(pu['busy_fraction'])} of the run; "
                f"peak {percent(peak['fraction'])} in "
                f"[{count(peak['start_us'])}, {count(peak['end_us'])}) us; {escape(shares)}"
            )
    out.append(verdict(report))
    if props is not None and props.results:
        vacuous = [r.id for r in props.results if r.ok and r.vacuous]
        out.append(
            (
                "[green]all properties hold[/]"
                if props.ok
                else f"[bold red]{len(props.failed)} property(ies) failed:[/] "
                f"{escape(', '.join(props.failed))}"
            )
            + (f" ({len(vacuous)} vacuous: {escape(', '.join(vacuous))})" if vacuous else "")
        )
    return out


def audit_all(
    logs: tuple[Path, ...],
    audit: Callable[[Path, Callable[[int], None] | None], Report],
    quiet: bool,
    engine: Engine | None = None,
) -> list[Entry]:
    """Every log's entry, in order (:func:`yamabico.cli.audits.audit_each`, kept)."""
    return list(audit_each(logs, audit, quiet, engine))


@click.command("verify")
@click.argument("logs", nargs=-1, required=True, type=click.Path(path_type=Path))
@json_option
@click.option(
    "--jsonl",
    "as_jsonl",
    is_flag=True,
    help="Print one JSON object per log, a line each, as each verdict arrives.",
)
@workers_option
@cluster_option
@click.option(
    "--junit",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Also write a JUnit XML report here.",
)
@force_option
@click.option(
    "--window-ms",
    type=click.IntRange(min=1),
    default=1000,
    show_default=True,
    help="Sliding window of occupancy-under-100 [ms].",
)
@click.option("--only", metavar="ID,...", help="Report only these invariant ids or property names.")
@click.option(
    "--props",
    "props_files",
    multiple=True,
    type=click.Path(dir_okay=False, path_type=Path),
    help="Also check the properties of this file (repeatable; docs/properties.md).",
)
@click.option(
    "--no-log-props",
    is_flag=True,
    help="Do not check the properties the log's own scenario carries ([[properties]]).",
)
@quiet_option
@click.option(
    "--timing",
    "with_timing",
    is_flag=True,
    help="Also judge response times against their bounds (yamabico timing, docs/timing.md).",
)
@click.pass_context
def verify_cmd(
    ctx: click.Context,
    logs: tuple[Path, ...],
    as_json: bool,
    junit: Path | None,
    force: bool,
    window_ms: int,
    only: str | None,
    quiet: bool,
    props_files: tuple[Path, ...] = (),
    no_log_props: bool = False,
    with_timing: bool = False,
    as_jsonl: bool = False,
    workers: int | None = None,
    cluster: str | None = None,
) -> None:
    """Audit each LOG against the paper's rules (the 15 invariants of docs/invariants.md).

    \b
    Examples:
      yamabico verify logs/corridor-s0.mcap
      yamabico verify logs/*.mcap --json --junit audit.xml
      yamabico verify run.mcap --only priority-dispatch,buffers-freed
      yamabico verify run.mcap --props scenarios/props/walw.props
      yamabico verify run.mcap --timing
      yamabico verify logs/*.mcap --workers 8 --jsonl   # a fleet's logs, a verdict a line
    """
    if as_json and as_jsonl:
        raise YamabicoError("--json and --jsonl: choose one")
    if junit is not None:
        check_output(junit, inputs=logs, suffixes=(".xml",), force=force, what="--junit")
    maybe = not no_log_props and any(_mentions_properties(path) for path in logs)
    if props_files or maybe:
        from yamabico.cli.propcheck import has_log_props, load_files

        file_props = load_files(props_files)
        with_props = bool(file_props) or (maybe and any(has_log_props(path) for path in logs))
    else:
        file_props, with_props = [], False
    if with_props:
        _verify_with_props(
            ctx,
            logs,
            file_props,
            not no_log_props,
            as_json,
            junit,
            window_ms,
            only,
            quiet,
            with_timing,
        )
        return
    selected = parse_only(only.split(",")) if only is not None else None
    audit = functools.partial(audit_path, window_ms=window_ms, only=selected)
    kept: list[Entry] | None = [] if junit is not None else None  # JUnit needs them all
    stream = JsonStream(lines=as_jsonl) if as_json or as_jsonl else None
    unreadable = failed = False
    with open_engine(workers, cluster=cluster, units=len(logs)) as engine:
        for entry in audit_each(logs, audit, quiet, engine):
            for note in entry.notes if isinstance(entry, Report) else ():
                click.echo(f"note: {note}", err=True)
            # Response times of the readable logs only (an unreadable one has its entry).
            timing = None
            if with_timing and not isinstance(entry, Unreadable):
                timing = timing_log(entry.path)
            unreadable = unreadable or isinstance(entry, Unreadable)
            failed = failed or not entry.ok or (timing is not None and not timing.ok)
            if kept is not None:
                kept.append(entry)
            if stream is not None:
                obj = entry.to_dict()
                if timing is not None:
                    obj["timing"] = timing.to_json_obj()
                    obj["ok"] = obj["ok"] and timing.ok
                stream.add(obj)
            elif not quiet:
                if isinstance(entry, Unreadable):
                    show(f"[bold red]unreadable:[/] {escape(entry.error)}")
                    continue
                show(*_table(entry))
                if timing is not None:
                    show_with(functools.partial(_draw_timing, timing))
    if stream is not None:
        stream.close()
    if junit is not None and kept is not None:
        write_bytes(junit, to_junit(kept))
    if unreadable:
        ctx.exit(EXIT_UNREADABLE)
    if failed:
        ctx.exit(EXIT_FAILED)


def _draw_timing(t: TimingReport, console: Console) -> None:
    render_timing(t, console)


def graph_obj(output: Path, nodes: int, edges: int, problem: str | None) -> dict[str, Any]:
    """``graph --json``: what was written (shape in the README)."""
    return {
        "output": str(output),
        "nodes": nodes,
        "edges": edges,
        "complete": problem is None,
        "problem": problem,
    }


def _verify_with_props(
    ctx: click.Context,
    logs: tuple[Path, ...],
    file_props: list[Property],
    log_props: bool,
    as_json: bool,
    junit: Path | None,
    window_ms: int,
    only: str | None,
    quiet: bool,
    with_timing: bool,
) -> None:
    """``verify`` with user properties: the same outputs, a row per property added."""
    from yamabico.cli.propcheck import add_junit, audit
    from yamabico.cli.propcheck import to_json as props_json

    err = Console(stderr=True)
    pairs: list[tuple[Report, PropsReport]] = []
    with events_bar(err, disable=quiet or not err.is_terminal) as bar:
        for path in logs:
            task = bar.add_task(escape(str(path)), total=None)

            def show(n: int, task: TaskID = task) -> None:
                bar.update(task, completed=n)

            pairs.append(
                audit(
                    path,
                    file_props,
                    log_props=log_props,
                    window_ms=window_ms,
                    only=only,
                    on_progress=show,
                )
            )
    if junit is not None:
        xml = add_junit(to_junit([r for r, _ in pairs]), [p for _, p in pairs])
        try:
            junit.write_bytes(xml)
        except OSError as exc:
            raise click.ClickException(f"cannot write {junit}: {exc.strerror}") from None
    timings = [timing_log(path) for path in logs] if with_timing else []
    ok = all(r.ok and p.ok for r, p in pairs) and all(t.ok for t in timings)
    if as_json:
        entries = [props_json(r, p) for r, p in pairs]
        for entry, t in zip(entries, timings, strict=False):
            entry["timing"] = t.to_json_obj()
        click.echo(json.dumps({"ok": ok, "logs": entries}))
    else:
        console = Console(highlight=False)
        for i, (report, preport) in enumerate(pairs):
            _render(report, console, preport)
            if with_timing:
                render_timing(timings[i], console)
    sys.stdout.flush()
    if not ok:
        ctx.exit(1)


@click.command("graph")
@click.argument("log", type=click.Path(path_type=Path))
@click.option(
    "-o",
    "--output",
    required=True,
    type=click.Path(dir_okay=False, path_type=Path),
    help="Where to write the graph: .graphml, .dot or .json (node-link).",
)
@force_option
@json_option
@quiet_option
def graph_cmd(log: Path, output: Path, force: bool, as_json: bool, quiet: bool) -> None:
    """Write LOG's process/message graph: processes, message flows, parent -> child.

    \b
    Example:
      yamabico graph logs/corridor-s0.mcap -o corridor.graphml
    """
    check_output(output, inputs=[log], suffixes=SUFFIXES, force=force, what="-o")
    check_suffix(output)  # a suffix no format uses (``-o graph``) is refused too
    with open_log(log) as reader:
        g = build_graph(reader.events())
        problem = None if reader.complete else reader.problem
    for note in reader.notes:
        click.echo(f"note: {note}", err=True)
    write_graph(g, output)
    if problem is not None:
        click.echo(f"warning: {log} is incomplete ({problem}); graph of what was read", err=True)
    nodes, edges = g.number_of_nodes(), g.number_of_edges()
    if as_json:
        echo_json(graph_obj(output, nodes, edges, problem))
    elif not quiet:
        show(f"{output}: {count(nodes)} nodes, {count(edges)} edges", markup=False)


__all__ = ["graph_cmd", "verify_cmd"]
