"""``yamabico record [SCENARIO]``: run a scenario and record it to MCAP."""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import click
from rich.console import Console
from rich.progress import (
    BarColumn,
    Progress,
    TaskProgressColumn,
    TextColumn,
    TimeRemainingColumn,
)

from yamabico.cli.options import force_option, json_option, quiet_option
from yamabico.cli.textout import count, echo_json, percent, seconds, show
from yamabico.errors import YamabicoError
from yamabico.fuzz.record import record_fuzz
from yamabico.fuzz.sanity import check_fuzz_scenario
from yamabico.fuzz.scenario import is_fuzz_scenario, parse_scenario
from yamabico.outputs import OutputError, check_folder, check_output
from yamabico.sim import builtins
from yamabico.sim.recording import Summary, record
from yamabico.sim.sanity import check_scenario
from yamabico.trace.reader import open_log

US = 1_000_000
#: The longest run ``--duration`` accepts [s]: MCAP times are u64 nanoseconds (~584 years).
MAX_DURATION_S = 1e9
LOGS = Path("logs")


class Duration(click.ParamType):  # type: ignore[type-arg]
    """Simulated seconds: a finite number > 0 (not ``inf`` or ``nan``)."""

    name = "SECONDS"

    def convert(
        self, value: Any, param: click.Parameter | None, ctx: click.Context | None
    ) -> float:
        try:
            seconds_ = float(value)
        except (TypeError, ValueError):
            self.fail(f"{value!r} is not a number of seconds", param, ctx)
        if not math.isfinite(seconds_) or not 0 < seconds_ <= MAX_DURATION_S:
            self.fail(
                f"{value!r} is not a finite number of seconds in (0, {MAX_DURATION_S:g}]",
                param,
                ctx,
            )
        return seconds_


def duration_tag(duration_us: int) -> str:
    """``60s``, ``2.5s``: a duration as the default file name says it."""
    text = f"{duration_us / US:.6f}".rstrip("0").rstrip(".")
    return f"{text}s"


def default_output(name: str, seed: int, duration_us: int, default_us: int) -> Path:
    """``logs/<name>-s<seed>.mcap``, with ``-<duration>s`` when not the scenario's own."""
    tag = "" if duration_us == default_us else f"-{duration_tag(duration_us)}"
    return LOGS / f"{name}-s{seed}{tag}.mcap"


def same_run(
    name: str, text: str, seed: int, duration_us: int, *, foxglove: bool = True
) -> Callable[[Path], bool]:
    """Whether an existing log was recorded from this scenario, seed and duration
    (and with the Foxglove channels or without them, as this run will be).

    Such a file holds the very bytes the run is about to write (a run is a pure
    function of them and the version), so replacing it loses nothing.
    """

    def check(path: Path) -> bool:
        from yamabico import __version__

        try:
            with open_log(path) as log:
                meta = log.metadata
                same = (
                    meta.get("scenario") == name
                    and meta.get("seed") == str(seed)
                    and meta.get("duration_us") == str(duration_us)
                    and meta.get("yamabico_version") == __version__
                    and log.scenario_text == text
                )
                # (The one setting the metadata does not say: a pass over the log.)
                return same and foxglove == any(
                    topic.startswith("/foxglove/") for topic in log.message_counts
                )
        except YamabicoError:
            return False

    return check


def choose_output(
    output: Path | None,
    *,
    name: str,
    text: str,
    seed: int,
    duration_us: int,
    default_us: int,
    inputs: list[Path],
    force: bool,
    foxglove: bool = True,
) -> Path:
    """The log's path, checked: never an input, never an existing file without ``--force``."""
    if output is not None:
        return check_output(output, inputs=inputs, suffixes=(".mcap",), force=force, what="-o")
    path = default_output(name, seed, duration_us, default_us)
    if not path.parent.exists():
        path.parent.mkdir()  # logs/ is where recordings go, by convention
    elif not path.parent.is_dir():
        raise OutputError(
            f"cannot record to {path}: {path.parent} is a file, not a folder "
            "(move it away or pass -o PATH)"
        )
    check_folder(path)
    return check_output(
        path,
        inputs=inputs,
        suffixes=(".mcap",),
        force=force,
        replaceable=same_run(name, text, seed, duration_us, foxglove=foxglove),
    )


def summary_obj(summary: Summary, scenario: str, seed: int) -> dict[str, Any]:
    """``record --json``: the summary as one JSON object (shape in the README)."""
    return {
        "scenario": scenario,
        "seed": seed,
        "run_end": {"reason": summary.reason, "t_end_us": summary.t_end_us},
        "events": summary.events,
        "messages": summary.messages,
        "occupancy": dict(summary.occupancy),
        "output": str(summary.path),
    }


def print_summary(summary: Summary, label: str) -> None:
    """The events, messages, per-PU occupancy, run_end reason and output path."""
    busy = ", ".join(f"{pu} {percent(share)}" for pu, share in summary.occupancy.items())
    show(
        f"scenario   {label}",
        f"run_end    {summary.reason} at {seconds(summary.t_end_us)} simulated",
        f"events     {count(summary.events)}",
        f"messages   {count(summary.messages)}",
        f"occupancy  {busy}",
        f"output     {summary.path}",
        markup=False,
    )


def warn_findings(source: str, findings: list[str], *, strict: bool) -> None:
    """One ``warning:`` line per finding; with ``strict`` any finding is an error (exit 2)."""
    for finding in findings:
        click.echo(f"warning: {source}: {finding}", err=True)
    if strict and findings:
        raise YamabicoError(
            f"{source}: {len(findings)} warning(s) above and --strict: nothing recorded"
        )


def err_console() -> Console:
    """Where the progress bar goes (a function, so tests can give it a terminal)."""
    return Console(stderr=True)


def with_bar(
    name: str, until_us: int, quiet: bool, run: Callable[[Callable[[int], None] | None], Summary]
) -> Summary:
    """Run ``run(on_progress)`` under a bar over simulated time, on a terminal."""
    err = err_console()
    if quiet or not err.is_terminal:
        return run(None)
    with Progress(
        TextColumn(f"[bold]{name}[/]"),
        BarColumn(),
        TaskProgressColumn(),
        TextColumn("{task.completed:.0f}/{task.total:.0f} s simulated"),
        TimeRemainingColumn(),
        console=err,
        transient=True,
    ) as bar:
        task = bar.add_task("record", total=until_us / US)
        summary = run(lambda t: bar.update(task, completed=t / US))
        # A run that ended early (the robot escaped) ends the bar at 100 %: its
        # total becomes the time the run actually lasted.
        end = summary.t_end_us / US
        bar.update(task, total=end, completed=end)
        bar.refresh()
    return summary


@click.command("record")
@click.argument("scenario", required=False, default=builtins.DEFAULT)
@click.option(
    "--seed", type=int, default=0, show_default=True, help="Seed of the run's randomness."
)
@click.option(
    "--duration",
    type=Duration(),
    default=None,
    help="Simulated seconds (default: the scenario's run.duration_s).",
)
@click.option(
    "-o",
    "--output",
    type=click.Path(path_type=Path),
    default=None,
    help="Output file (default: logs/<name>-s<seed>.mcap, -<N>s added for another duration).",
)
@force_option
@click.option("--strict", is_flag=True, help="Refuse (exit 2) a scenario that cannot work.")
@click.option(
    "--no-foxglove",
    "no_foxglove",
    is_flag=True,
    help="Leave out the Foxglove channels (/foxglove/scene, tf, pose, log).",
)
@click.option(
    "--props",
    "props_files",
    multiple=True,
    type=click.Path(dir_okay=False, path_type=Path),
    help="Check the properties of this file while recording (repeatable; docs/properties.md).",
)
@click.option(
    "--stop-on-violation",
    is_flag=True,
    help="End the run at the first property violation (run_end reason 'property').",
)
@json_option
@quiet_option
@click.pass_context
def record_cmd(
    ctx: click.Context,
    scenario: str,
    seed: int,
    duration: float | None,
    output: Path | None,
    force: bool,
    strict: bool,
    no_foxglove: bool,
    props_files: tuple[Path, ...],
    stop_on_violation: bool,
    as_json: bool,
    quiet: bool,
) -> None:
    """Run SCENARIO (a built-in name or a .toml file; default: maze) and record it.

    \b
    Examples:
      yamabico record                       # the maze -> logs/maze-s0.mcap
      yamabico record l-corner --seed 3
      yamabico record my-maze.toml --duration 60 -o /tmp/run.mcap
      yamabico record --no-foxglove          # only /rcs/events and /sim/*
      yamabico record --props scenarios/props/walw.props --stop-on-violation
    """
    inputs = [Path(scenario)] if Path(scenario).is_file() else []
    inputs += list(props_files)
    fuzz_text = _fuzz_scenario_text(scenario)
    watch = None
    if fuzz_text is not None:
        if props_files:
            raise YamabicoError("--props checks the paper's robot runs, not generated machines")
        fuzz = parse_scenario(fuzz_text)
        name, text, default_us = Path(scenario).stem, fuzz_text, fuzz.until_us
        label = f"{name} (generated by yamabico fuzz, seed {seed})"
        source, findings = scenario, check_fuzz_scenario(fuzz)
    else:
        sc = builtins.resolve(scenario)
        name, text, default_us = sc.name, sc.text, sc.duration_us
        label = f"{sc.name} (seed {seed})"
        source, findings = sc.source, check_scenario(sc)
        if props_files or sc.properties:  # the property language is imported only then
            from yamabico.cli.propcheck import Online, load_files
            from yamabico.props.scenario import from_scenario

            props = load_files(props_files)
            given = {p.name for p in props}
            own = from_scenario(sc.text, f"{sc.source} (scenario)")
            props += [p for p in own if p.name not in given]
            watch = Online(props, stop_on_violation=stop_on_violation) if props else None
    warn_findings(source, findings, strict=strict)
    until = default_us if duration is None else round(duration * US)
    path = choose_output(
        output,
        name=name,
        text=text,
        seed=seed,
        duration_us=until,
        default_us=default_us,
        inputs=inputs,
        force=force,
        foxglove=not no_foxglove,
    )
    if fuzz_text is not None:
        summary = with_bar(
            name,
            until,
            quiet,
            lambda _: record_fuzz(
                fuzz_text, seed, path, duration_us=until, foxglove=not no_foxglove
            ),
        )
    else:
        summary = with_bar(
            name,
            until,
            quiet,
            lambda on_progress: record(
                sc,
                seed,
                path,
                duration_us=until,
                on_progress=on_progress,
                foxglove=not no_foxglove,
                watch=watch,
            ),
        )
    if as_json:
        echo_json(summary_obj(summary, name, seed))
    elif not quiet:
        print_summary(summary, label)
    if watch is not None:
        report = watch.report()
        if not as_json and not quiet:
            vacuous = [r.id for r in report.results if r.ok and r.vacuous]
            held = len(report.results) - len(report.failed)
            lines = [
                f"properties {held} of {len(report.results)} hold"
                + (f" ({len(vacuous)} vacuous: {', '.join(vacuous)})" if vacuous else "")
            ]
            lines += [
                f"  FAIL     {r.id}: {r.count} violation(s); first: {r.violations[0]}"
                for r in report.results
                if not r.ok
            ]
            show(*lines, markup=False)
        if not report.ok:
            ctx.exit(1)


def _fuzz_scenario_text(spec: str) -> str | None:
    """The text of ``spec`` when it is a fuzz scenario file (a counterexample's .toml)."""
    path = Path(spec)
    if not spec.endswith(".toml") or not path.is_file():
        return None
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        return None  # the simulator's loader gives the one-line error
    return text if is_fuzz_scenario(text) else None
