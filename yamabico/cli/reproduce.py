"""``yamabico reproduce LOG``: re-run the scenario and seed a log carries; compare.

Exit 0 when the re-run gives the recorded events exactly (for a log cut short:
every event it holds, "identical up to seq N, where the log ends"); 1 at the
first difference, with its ``seq`` and both events side by side; 2 when the
file is not a yamabico log or carries no scenario.
"""

from __future__ import annotations

import click
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from yamabico.fuzz.reproduce import Divergence, reproduce
from yamabico.trace.events import Event, to_builtins

EXIT_OK = 0
EXIT_DIVERGED = 1


def _fields(event: Event | None) -> dict[str, object]:
    return {} if event is None else to_builtins(event)


def side_by_side(d: Divergence) -> Table:
    """A table of the two events' fields, differing fields marked."""
    rec, new = _fields(d.recorded), _fields(d.rerun)
    table = Table(title=f"first difference at seq {d.seq}", title_justify="left")
    table.add_column("field")
    table.add_column("recorded")
    table.add_column("re-run")
    names = list(rec) + [k for k in new if k not in rec]
    for name in names:
        a = repr(rec[name]) if name in rec else "-"
        b = repr(new[name]) if name in new else "-"
        mark = "" if a == b else "[bold red]"
        table.add_row(f"{mark}{name}", a, b)
    if not names:
        table.add_row("-", "(none)", "(none)")
    return table


@click.command("reproduce")
@click.argument("log", type=click.Path(dir_okay=False))
def reproduce_cmd(log: str) -> None:
    """Re-run LOG's scenario and seed and compare the events one by one.

    \b
    Examples:
      yamabico reproduce logs/maze-s0.mcap
      yamabico reproduce logs/counterexample-1a2b3c4d5e6f.mcap
    """
    result = reproduce(log)
    out = Console(soft_wrap=True)
    head = f"{result.path}: scenario {result.scenario}, seed {result.seed}"
    d = result.divergence
    if d is None and result.cut is not None:
        upto = "" if result.last_seq is None else f" up to seq {result.last_seq}"
        out.print(
            f"{head}: identical{upto}, where the log ends (incomplete: {escape(result.cut)}); "
            f"{result.compared} events compared",
            highlight=False,
        )
        raise click.exceptions.Exit(EXIT_OK)
    if d is None:
        tail = " (up to its interruption)" if result.interrupted else ""
        if result.crash is not None:
            tail = f"; the kernel raised again where the log ends: {result.crash}"
        out.print(f"{head}: identical, {result.compared} events{tail}", highlight=False)
        raise click.exceptions.Exit(EXIT_OK)
    out.print(
        f"{head}: [red]diverged[/] at seq {d.seq} after {result.compared} identical events"
        + (f" ({escape(d.note)})" if d.note else ""),
        highlight=False,
    )
    out.print(side_by_side(d))
    raise click.exceptions.Exit(EXIT_DIVERGED)
