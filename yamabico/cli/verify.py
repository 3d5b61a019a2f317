"""``yamabico verify LOG...`` audits logs against the paper's rules; ``yamabico graph``
writes a log's process/message graph.

Exit codes: 0 every invariant holds, 1 some invariant failed (an incomplete log
fails ``log-complete``), 2 a file that is not a readable yamabico log, an
unknown invariant id or a bad output path.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING

import click
from rich.console import Console
from rich.markup import escape
from rich.progress import BarColumn, Progress, TaskID, TextColumn, TimeElapsedColumn
from rich.table import Table

from yamabico.cli.timing import render as render_timing
from yamabico.timing import timing_log
from yamabico.trace.reader import open_log
from yamabico.verify import Report, build_graph, to_json_obj, to_junit, verify_log, write_graph
from yamabico.verify.graph import check_suffix
from yamabico.verify.invariants import parse_only

if TYPE_CHECKING:
    from yamabico.props import Property
    from yamabico.props import Report as PropsReport


def _mentions_properties(path: Path) -> bool:
    """Whether the log's scenario may carry ``[[properties]]`` (a cheap look: the
    property language is imported only for a log that may need it)."""
    with open_log(path) as log:
        text = log.scenario_text
    return bool(text and "properties" in text)


def _render(report: Report, console: Console, props: PropsReport | None = None) -> None:
    table = Table(
        title=f"{escape(report.path)}: {report.events:,} events"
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
            example = f"seq {first.seq}, t={first.t} us, {who}: {first.message}"
        table.add_row(
            r.id,
            "[green]pass[/]" if r.ok else "[bold red]FAIL[/]",
            str(r.count),
            escape(example),
        )
    if props is not None and props.results:
        table.columns[0].header = "invariant / property"
        table.add_section()
    for p in props.results if props is not None else []:
        w = p.violations[0] if p.violations else None
        verdict = {"pass": "[green]pass[/]", "vacuous": "[yellow]vacuous[/]"}.get(
            p.verdict, "[bold red]FAIL[/]"
        )
        table.add_row(escape(p.id), verdict, str(p.count), escape(str(w or "")))
    console.print(table)
    occ = next((r for r in report.invariants if r.id == "occupancy-under-100"), None)
    if occ is not None:
        for pu in occ.details.get("pus", []):
            peak = pu["peak_window"]
            shares = ", ".join(f"{p['name']} {100 * p['share']:.1f}%" for p in pu["processes"])
            console.print(
                f"  occupancy {escape(pu['pu'])}: {100 * pu['busy_fraction']:.2f}% of the run; "
                f"peak {100 * peak['fraction']:.2f}% in "
                f"[{peak['start_us']:,}, {peak['end_us']:,}) us; {escape(shares)}"
            )
    verdict = (
        "[green]all invariants hold[/]"
        if report.ok
        else (f"[bold red]{len(report.failed)} invariant(s) failed:[/] {', '.join(report.failed)}")
    )
    console.print(verdict)
    if props is not None and props.results:
        vacuous = [r.id for r in props.results if r.ok and r.vacuous]
        console.print(
            (
                "[green]all properties hold[/]"
                if props.ok
                else f"[bold red]{len(props.failed)} property(ies) failed:[/] "
                f"{escape(', '.join(props.failed))}"
            )
            + (f" ({len(vacuous)} vacuous: {escape(', '.join(vacuous))})" if vacuous else "")
        )


@click.command("verify")
@click.argument("logs", nargs=-1, required=True, type=click.Path(path_type=Path))
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object, no table.")
@click.option(
    "--junit", type=click.Path(dir_okay=False, path_type=Path), help="Also write JUnit XML here."
)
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
@click.option("--quiet", is_flag=True, help="No progress bar.")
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
    window_ms: int,
    only: str | None,
    quiet: bool,
    props_files: tuple[Path, ...] = (),
    no_log_props: bool = False,
    with_timing: bool = False,
) -> None:
    """Audit each LOG against the paper's rules (the 15 invariants of docs/invariants.md).

    \b
    Examples:
      yamabico verify logs/corridor-s0.mcap
      yamabico verify logs/*.mcap --json --junit audit.xml
      yamabico verify run.mcap --only priority-dispatch,buffers-freed
      yamabico verify run.mcap --props scenarios/props/walw.props
      yamabico verify run.mcap --timing
    """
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
    err = Console(stderr=True)
    if quiet or not err.is_terminal:
        reports = [verify_log(path, window_ms=window_ms, only=selected) for path in logs]
    else:
        reports = []
        with Progress(
            TextColumn("{task.description}"),
            BarColumn(),
            TextColumn("{task.completed:,.0f} events"),
            TimeElapsedColumn(),
            console=err,
            transient=True,
        ) as bar:
            for path in logs:
                task = bar.add_task(escape(str(path)), total=None)

                def show(n: int, task: TaskID = task) -> None:
                    bar.update(task, completed=n)

                reports.append(
                    verify_log(path, window_ms=window_ms, only=selected, on_progress=show)
                )
    if junit is not None:
        try:
            junit.write_bytes(to_junit(reports))
        except OSError as exc:
            raise click.ClickException(f"cannot write {junit}: {exc.strerror}") from None
    timings = [timing_log(path) for path in logs] if with_timing else []
    if as_json:
        obj = to_json_obj(reports)
        if with_timing:
            obj["ok"] = obj["ok"] and all(t.ok for t in timings)
            for entry, t in zip(obj["logs"], timings, strict=True):
                entry["timing"] = t.to_json_obj()
        click.echo(json.dumps(obj))
    else:
        console = Console(highlight=False)
        for i, report in enumerate(reports):
            _render(report, console)
            if with_timing:
                render_timing(timings[i], console)
    sys.stdout.flush()
    if not all(r.ok for r in reports) or not all(t.ok for t in timings):
        ctx.exit(1)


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
    with Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        TextColumn("{task.completed:,.0f} events"),
        TimeElapsedColumn(),
        console=err,
        transient=True,
        disable=quiet or not err.is_terminal,
    ) as bar:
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
def graph_cmd(log: Path, output: Path) -> None:
    """Write LOG's process/message graph: processes, message flows, parent -> child.

    \b
    Example:
      yamabico graph logs/corridor-s0.mcap -o corridor.graphml
    """
    check_suffix(output)
    with open_log(log) as reader:
        g = build_graph(reader.events())
        problem = None if reader.complete else reader.problem
    try:
        write_graph(g, output)
    except OSError as exc:
        raise click.ClickException(f"cannot write {output}: {exc.strerror}") from None
    if problem is not None:
        click.echo(f"warning: {log} is incomplete ({problem}); graph of what was read", err=True)
    click.echo(f"{output}: {g.number_of_nodes()} nodes, {g.number_of_edges()} edges")


__all__ = ["graph_cmd", "verify_cmd"]
