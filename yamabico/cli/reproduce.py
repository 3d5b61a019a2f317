"""``yamabico reproduce LOG``: re-run the scenario and seed a log carries; compare.

Exit 0 when the re-run gives the recorded events exactly (for a log cut short:
every event it holds, "identical up to seq N, where the log ends"); 1 at the
first difference, with its ``seq`` and both events side by side; 2 when the
file is not a yamabico log or carries no scenario.
"""

from __future__ import annotations

from typing import Any

import click
from rich.markup import escape
from rich.table import Table

from yamabico.cli.options import json_option, quiet_option
from yamabico.cli.textout import count, echo_json, show
from yamabico.fuzz.reproduce import Divergence, ReproduceResult, reproduce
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


def result_obj(result: ReproduceResult) -> dict[str, Any]:
    """``reproduce --json``: the verdict as one JSON object (shape in the README)."""
    d = result.divergence
    return {
        "path": result.path,
        "scenario": result.scenario,
        "seed": result.seed,
        "identical": d is None,
        "compared": result.compared,
        "interrupted": result.interrupted,
        "crash": result.crash,
        "divergence": None
        if d is None
        else {
            "seq": d.seq,
            "note": d.note,
            "recorded": None if d.recorded is None else to_builtins(d.recorded),
            "rerun": None if d.rerun is None else to_builtins(d.rerun),
        },
    }


@click.command("reproduce")
@click.argument("log", type=click.Path(dir_okay=False))
@json_option
@quiet_option
def reproduce_cmd(log: str, as_json: bool, quiet: bool) -> None:
    """Re-run LOG's scenario and seed and compare the events one by one.

    \b
    Examples:
      yamabico reproduce logs/maze-s0.mcap
      yamabico reproduce logs/counterexample-1a2b3c4d5e6f.mcap
    """
    result = reproduce(log)
    d = result.divergence
    code = EXIT_OK if d is None else EXIT_DIVERGED
    if as_json:
        echo_json(result_obj(result))
        raise click.exceptions.Exit(code)
    if quiet:
        raise click.exceptions.Exit(code)
    head = escape(f"{result.path}: scenario {result.scenario}, seed {result.seed}")
    if d is None and result.cut is not None:
        upto = "" if result.last_seq is None else f" up to seq {result.last_seq}"
        show(
            f"{head}: identical{upto}, where the log ends (incomplete: {escape(result.cut)}); "
            f"{count(result.compared)} events compared"
        )
        raise click.exceptions.Exit(code)
    if d is None:
        tail = " (up to its interruption)" if result.interrupted else ""
        if result.crash is not None:
            tail = f"; the kernel raised again where the log ends: {escape(result.crash)}"
        show(f"{head}: identical, {count(result.compared)} events{tail}")
        raise click.exceptions.Exit(code)
    show(
        f"{head}: [red]diverged[/] at seq {d.seq} after {count(result.compared)} identical events"
        + (f" ({escape(d.note)})" if d.note else ""),
        side_by_side(d),
    )
    raise click.exceptions.Exit(code)
