"""``yamabico timing LOG``: observed response times beside the bound of a response-time
analysis, per process and per chain (docs/timing.md).

Exit codes: 0 no bound exceeded and no declared deadline missed, 1 one was, 2 a file
that is not a readable yamabico log or a ``[timing]`` table that cannot be used.
"""

from __future__ import annotations

import functools
from pathlib import Path

import click
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from yamabico.cli.options import quiet_option
from yamabico.cli.textout import echo_json, show_with
from yamabico.timing import ChainSpec, TimingReport, timing_log
from yamabico.timing.report import MISSED, OBSERVED_NOTE, OK, VIOLATION


def _us(value: int | None) -> str:
    return "-" if value is None else f"{value:,}"


def _colour(verdict: str) -> str:
    if verdict in (OK, "met"):
        return f"[green]{escape(verdict)}[/]"
    if verdict in (VIOLATION, MISSED):
        return f"[bold red]{verdict}[/]"
    return f"[yellow]{escape(verdict)}[/]"


def render(report: TimingReport, console: Console) -> None:
    """The tables of ``yamabico timing``."""
    title = f"{escape(report.path)}: {report.events:,} events"
    if not report.complete:
        title += f" (incomplete: {escape(report.problem or '?')})"
    table = Table(title=title, title_justify="left")
    for col, justify in (
        ("process", "left"),
        ("prio", "right"),
        ("jobs", "right"),
        ("WCET obs", "right"),
        ("arrivals", "left"),
        ("bound R", "right"),
        ("resp max", "right"),
        ("p99", "right"),
        ("slack", "right"),
        ("verdict", "left"),
    ):
        table.add_column(col, justify=justify)  # type: ignore[arg-type]
    notes: list[str] = []
    observed: list[str] = []
    for p in report.processes:
        verdict = _colour(p.verdict)
        if p.verdict_seq is not None:
            verdict += f" seq {p.verdict_seq}"
        bound = _us(p.bound_us) + ("*" if p.model == "observed" and p.bound_us is not None else "")
        table.add_row(
            escape(f"{p.pu}/{p.name}"),
            str(p.priority),
            f"{p.jobs:,}",
            _us(p.exec_max_us),
            escape(p.arrival or "-"),
            bound,
            _us(p.resp_max_us),
            _us(p.resp_p99_us),
            _us(p.slack_us),
            verdict,
        )
        if p.model == "declared":
            notes.append(
                f"  {escape(p.pu)}/{escape(p.name)}: declared WCET {_us(p.wcet_us)} us, "
                f"arrivals {escape(p.arrival)}"
            )
        if p.why == OBSERVED_NOTE:
            observed.append(f"{p.pu}/{p.name}")
        elif p.why:
            notes.append(f"  {escape(p.pu)}/{escape(p.name)}: {escape(p.why)}")
        if p.period_us is not None:
            mean, lo, hi = p.period_us
            notes.append(
                f"  {escape(p.pu)}/{escape(p.name)}: alarm-driven, observed period "
                f"{mean:,} us (min {lo:,}, max {hi:,})"
            )
    console.print(table)
    console.print("  times in us; arrivals as analysed: T period, J jitter, dmin least gap")
    if observed:
        console.print(f"  * models from the log ({OBSERVED_NOTE}): {escape(', '.join(observed))}")
    for line in notes:
        console.print(line)
    declared = [p for p in report.processes if p.deadline_us is not None]
    if declared:
        console.print("deadlines declared in the scenario:")
        for p in declared:
            seq = f" seq {p.deadline_seq}" if p.deadline_seq is not None else ""
            console.print(
                f"  {escape(p.pu)}/{escape(p.name)}: D = {p.deadline_us:,} us, "
                f"worst {_us(p.resp_max_us)} us, bound {_us(p.bound_us)} us: "
                f"{_colour(p.deadline_verdict or '?')}{seq}"
            )
    for c in report.chains:
        name = escape(" -> ".join(c.path))
        seq = f" seq {c.lat_max_seq}" if c.lat_max_seq is not None else ""
        line = (
            f"chain {name}: {c.instances:,} instances, latency max {_us(c.lat_max_us)} us{seq}, "
            f"p99 {_us(c.lat_p99_us)} us; bound {_us(c.bound_us)} us ({c.model or 'no model'}, "
            f"{report.iterations} holistic iteration(s)): {_colour(c.verdict)}"
        )
        if c.why:
            line += f" ({escape(c.why)})"
        if c.deadline_us is not None:
            line += f"; deadline {c.deadline_us:,} us {_colour(c.deadline_verdict or '?')}"
        console.print(line)
    if report.ok:
        console.print("[green]no bound exceeded, no deadline missed[/]")
    else:
        for v in report.violations:
            console.print(f"[bold red]{escape(v)}[/]")


@click.command("timing")
@click.argument("log", type=click.Path(path_type=Path))
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object, no table.")
@click.option(
    "--scenario",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Take [timing] from this scenario file instead of the log's own scenario.",
)
@click.option(
    "--chain",
    "chains",
    multiple=True,
    metavar="A,B,C",
    help="Also time this message flow end to end (process names; repeatable).",
)
@quiet_option
@click.pass_context
def timing_cmd(
    ctx: click.Context,
    log: Path,
    as_json: bool,
    scenario: Path | None,
    chains: tuple[str, ...],
    quiet: bool,
) -> None:
    """Observed response times of LOG beside the bounds of a response-time analysis.

    Per process: jobs, execution time, arrivals, the bound R of a fixed-priority
    analysis (pyRTA) with the RCS context switch, observed response times, slack and
    a verdict: ok, VIOLATION (observed > bound, with the seq of the job),
    unschedulable (no bound), no-model. Inputs not declared in the scenario's
    [timing] table are taken from the log: "observed, not a guarantee".

    \b
    Examples:
      yamabico timing logs/maze-s0.mcap
      yamabico timing run.mcap --scenario timed.toml --json
      yamabico timing logs/maze-s0.mcap --chain SONAR,FLW,CD,LEG
    """
    extra = []
    for given in chains:
        path = tuple(n.strip() for n in given.split(","))
        if len(path) < 2 or not all(path) or len(set(path)) != len(path):
            raise click.BadParameter(
                f"{given!r}: name two or more different processes, e.g. SONAR,FLW",
                param_hint="--chain",
            )
        extra.append(ChainSpec(path))
    text = None
    if scenario is not None:
        from yamabico.sim.scenario import load_file  # checks [timing] with file and line

        text = load_file(scenario).text
    report = timing_log(log, scenario_text=text, scenario_source=str(scenario), chains=extra)
    if as_json:
        echo_json(report.to_json_obj())
    elif not quiet:
        show_with(functools.partial(render, report))
    if not report.ok:
        ctx.exit(1)


__all__ = ["render", "timing_cmd"]
