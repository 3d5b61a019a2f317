"""``yamabico ledger``: what the campaigns tried, seed by seed (the seed ledger).

One row per unit of a campaign (a fuzz slice): the command, the configuration's
hash, yamabico's version and commit, the seed that replays it, the verdict, what
failed and where its counterexample is (:mod:`yamabico.fleet.ledger`). Exit 0
when every row shown passed, 1 when one failed, 2 when there is no ledger.
"""

from __future__ import annotations

from pathlib import Path

import click
from rich.markup import escape
from rich.table import Table

from yamabico.cli.options import json_option, quiet_option
from yamabico.cli.textout import count, echo_json, show
from yamabico.fleet.ledger import PASS, Ledger


@click.command("ledger")
@click.argument(
    "path",
    required=False,
    default=Path("logs") / "ledger.sqlite",
    type=click.Path(dir_okay=False, path_type=Path),
)
@click.option("--failures", is_flag=True, help="Show only the units that failed.")
@json_option
@quiet_option
def ledger_cmd(path: Path, failures: bool, as_json: bool, quiet: bool) -> None:
    """Show the seed ledger at PATH (default: logs/ledger.sqlite).

    \b
    Examples:
      yamabico ledger
      yamabico ledger --failures --json
      yamabico ledger /shared/campaigns/ledger.sqlite
    """
    with Ledger(path, create=False) as ledger:
        rows = list(ledger.rows(failures=failures))
    ok = all(r.verdict == PASS for r in rows)
    if as_json:
        echo_json({"ledger": str(path), "ok": ok, "rows": [r.to_dict() for r in rows]})
    elif not quiet:
        title = f"{escape(str(path))}: {count(len(rows))} unit(s)"
        table = Table(title=title, title_justify="left")
        for name in ("command", "config", "commit", "unit", "runs", "verdict", "failed"):
            table.add_column(name, justify="right" if name == "runs" else "left")
        table.add_column("s", justify="right")
        table.add_column("counterexample")
        for r in rows:
            table.add_row(
                r.command,
                r.config_hash,
                r.commit_id[:12] or "?",
                r.unit,
                count(r.runs),
                "[green]pass[/]" if r.verdict == PASS else "[bold red]FAIL[/]",
                escape(r.failed),
                f"{r.duration_s:.2f}",
                escape(r.counterexample or ""),
            )
        show(table)
    raise click.exceptions.Exit(0 if ok else 1)
