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


def _render(report: Report, console: Console) -> None:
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
@click.option("--only", metavar="ID,...", help="Report only these invariant ids.")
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
    with_timing: bool = False,
) -> None:
    """Audit each LOG against the paper's rules (the 15 invariants of docs/invariants.md).

    \b
    Examples:
      yamabico verify logs/corridor-s0.mcap
      yamabico verify logs/*.mcap --json --junit audit.xml
      yamabico verify run.mcap --only priority-dispatch,buffers-freed
      yamabico verify run.mcap --timing
    """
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
