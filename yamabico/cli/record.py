"""``yamabico record [SCENARIO]``: run a scenario and record it to MCAP."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import click
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

from yamabico.errors import YamabicoError
from yamabico.sim import builtins
from yamabico.sim.recording import Summary, record
from yamabico.sim.scenario import Scenario

US = 1_000_000


def default_output(scenario: Scenario, seed: int) -> Path:
    """``logs/<name>-s<seed>.mcap``."""
    return Path("logs") / f"{scenario.name}-s{seed}.mcap"


def check_output(path: Path) -> None:
    """A one-line error when the output's folder is missing or not writable."""
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise YamabicoError(f"output folder {folder} does not exist (create it or pass -o PATH)")
    if not os.access(folder, os.W_OK):
        raise YamabicoError(f"output folder {folder} is not writable (pass -o PATH)")
    if path.is_dir():
        raise YamabicoError(f"output {path} is a folder; give a file name such as {path}/run.mcap")


def print_summary(summary: Summary, scenario: Scenario, seed: int) -> None:
    """The events, messages, per-PU occupancy, run_end reason and output path."""
    out = Console(soft_wrap=True, highlight=False)
    out.print(f"scenario   {scenario.name} (seed {seed})")
    out.print(f"run_end    {summary.reason} at {summary.t_end_us / US:.3f} s simulated")
    out.print(f"events     {summary.events}")
    out.print(f"messages   {summary.messages}")
    busy = ", ".join(f"{pu} {share:.1%}" for pu, share in summary.occupancy.items())
    out.print(f"occupancy  {busy}")
    out.print(f"output     {summary.path}")


@click.command("record")
@click.argument("scenario", required=False, default=builtins.DEFAULT)
@click.option(
    "--seed", type=int, default=0, show_default=True, help="Seed of the run's randomness."
)
@click.option(
    "--duration",
    type=click.FloatRange(min=0, min_open=True),
    default=None,
    help="Simulated seconds (default: the scenario's run.duration_s).",
)
@click.option(
    "-o",
    "--output",
    type=click.Path(path_type=Path),
    default=None,
    help="Output file (default: logs/<name>-s<seed>.mcap).",
)
@click.option("--quiet", is_flag=True, help="No progress bar.")
def record_cmd(
    scenario: str, seed: int, duration: float | None, output: Path | None, quiet: bool
) -> None:
    """Run SCENARIO (a built-in name or a .toml file; default: maze) and record it.

    \b
    Examples:
      yamabico record                       # the maze -> logs/maze-s0.mcap
      yamabico record l-corner --seed 3
      yamabico record my-maze.toml --duration 60 -o /tmp/run.mcap
    """
    sc = builtins.resolve(scenario)
    if output is None:
        path = default_output(sc, seed)
        path.parent.mkdir(exist_ok=True)  # logs/ is where recordings go, by convention
    else:
        path = output
    check_output(path)
    until = sc.duration_us if duration is None else round(duration * US)
    if quiet or not sys.stderr.isatty():
        summary = record(sc, seed, path, duration_us=until)
    else:
        with Progress(
            TextColumn(f"[bold]{sc.name}[/]"),
            BarColumn(),
            TextColumn("{task.completed:.0f}/{task.total:.0f} s simulated"),
            TimeRemainingColumn(),
            console=Console(stderr=True),
            transient=True,
        ) as bar:
            task = bar.add_task("record", total=until / US)
            summary = record(
                sc,
                seed,
                path,
                duration_us=until,
                on_progress=lambda t: bar.update(task, completed=t / US),
            )
    print_summary(summary, sc, seed)
