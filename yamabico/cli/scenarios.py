"""``yamabico scenarios``: list the built-in scenarios."""

from __future__ import annotations

import click
from rich.console import Console
from rich.table import Table

from yamabico.sim import builtins


@click.command("scenarios")
def scenarios_cmd() -> None:
    """List the built-in scenarios with a one-line description each.

    \b
    Example:
      yamabico scenarios
      yamabico record dead-end
    """
    table = Table(box=None, show_header=True, pad_edge=False)
    table.add_column("name", style="bold")
    table.add_column("description")
    for name, text in builtins.descriptions():
        mark = " (default)" if name == builtins.DEFAULT else ""
        table.add_row(name + mark, text)
    Console(soft_wrap=True).print(table)
