"""``yamabico scenarios``: list the built-in scenarios, or check a scenario file."""

from __future__ import annotations

from pathlib import Path

import click
from rich.table import Table

from yamabico.cli.options import json_option, quiet_option
from yamabico.cli.textout import echo_json, show
from yamabico.errors import YamabicoError
from yamabico.sim import builtins


def _findings(spec: str) -> tuple[str, str, list[str]]:
    """(name, source, findings) of a built-in name or a scenario file (a fuzz one too)."""
    path = Path(spec)
    if spec.endswith(".toml") and path.is_file():
        from yamabico.fuzz.scenario import is_fuzz_scenario, parse_scenario

        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError):
            text = ""  # the simulator's loader gives the one-line error
        if is_fuzz_scenario(text):
            from yamabico.fuzz.sanity import check_fuzz_scenario

            return path.stem, spec, check_fuzz_scenario(parse_scenario(text))
    from yamabico.sim.sanity import check_scenario

    sc = builtins.resolve(spec)
    return sc.name, sc.source, check_scenario(sc)


@click.command("scenarios")
@click.option(
    "--check",
    "check",
    metavar="FILE",
    help="Load FILE (or a built-in name) and warn about what cannot work in it.",
)
@click.option("--strict", is_flag=True, help="With --check: exit 2 when there is a warning.")
@json_option
@quiet_option
def scenarios_cmd(check: str | None, strict: bool, as_json: bool, quiet: bool) -> None:
    """List the built-in scenarios with a one-line description each, or --check one.

    \b
    Examples:
      yamabico scenarios
      yamabico scenarios --check my-maze.toml --strict
    """
    if check is None:
        if strict:
            raise click.UsageError("--strict needs --check FILE")
        rows = builtins.descriptions()
        if as_json:
            echo_json(
                {
                    "default": builtins.DEFAULT,
                    "scenarios": [{"name": n, "description": d} for n, d in rows],
                }
            )
        elif not quiet:
            table = Table(box=None, show_header=True, pad_edge=False)
            table.add_column("name", style="bold")
            table.add_column("description")
            for name, text in rows:
                mark = " (default)" if name == builtins.DEFAULT else ""
                table.add_row(name + mark, text)
            show(table)
        return
    name, source, findings = _findings(check)
    for finding in findings:
        click.echo(f"warning: {source}: {finding}", err=True)
    if as_json:
        echo_json({"scenario": name, "source": source, "ok": not findings, "warnings": findings})
    elif not quiet:
        n = len(findings)
        show(f"{source}: " + ("it can work" if not n else f"{n} warning(s)"), markup=False)
    if strict and findings:
        raise YamabicoError(f"{source}: {len(findings)} warning(s) and --strict")
