"""``yamabico replay LOG``: open a recorded run in Rerun, scrubbable event by event.

With no flag it spawns the Rerun viewer; where no display is available it says
so in one line and writes ``LOG`` with the suffix ``.rrd`` instead. ``--save``
writes an ``.rrd`` file, ``--connect`` streams to a running viewer, ``--serve``
hosts the web viewer on 127.0.0.1 only and prints its URL.

Exit codes: 0 replayed (violations are shown in the recording, not as a
failure: ``yamabico verify`` is the audit's exit code), 2 a file that is not a
readable yamabico log, or a viewer that cannot be started or reached.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import click

from yamabico.replay import ReplayResult, plan, replay_log, serve_web


def _summary(result: ReplayResult, where: str) -> str:
    status = "complete" if result.complete else f"incomplete ({result.problem})"
    text = f"replayed {result.events:,} events, {result.t_end_us / 1e6:.3f} s of virtual time"
    text += f" ({status}); {where}"
    report = result.report
    if report is not None:
        if report.ok:
            text += "; every invariant holds"
        else:
            text += f"; {len(report.failed)} invariant(s) failed: {', '.join(report.failed)}"
            text += f" ({result.violations} shown under /verify/violations)"
    props = result.properties
    if props is not None and props.results:
        if props.ok:
            text += f"; every property holds ({len(props.results)})"
        else:
            text += f"; {len(props.failed)} property(ies) failed: {', '.join(props.failed)}"
    return text


@click.command("replay")
@click.argument("log", type=click.Path(path_type=Path))
@click.option(
    "--save",
    type=click.Path(dir_okay=False, path_type=Path),
    metavar="PATH.rrd",
    help="Write the recording to this .rrd file.",
)
@click.option("--serve", is_flag=True, help="Host the web viewer on 127.0.0.1 and print its URL.")
@click.option("--connect", metavar="URL", help="Stream to a running viewer (URL or port).")
@click.option("--no-verify", is_flag=True, help="Do not audit the log (no /verify/violations).")
@click.option(
    "--timing", is_flag=True, help="Add each process's response-time track (docs/timing.md)."
)
@click.option(
    "--window-ms",
    type=click.IntRange(min=1),
    default=1000,
    show_default=True,
    help="Sliding window of the occupancy plots [ms], as the verifier's.",
)
@click.option("--quiet", "-q", is_flag=True, help="Print only errors and the no-display notice.")
@click.option(
    "--props",
    "props_files",
    multiple=True,
    type=click.Path(dir_okay=False, path_type=Path),
    help="Show these properties' violations and pass/fail tracks (repeatable).",
)
@click.option("--no-log-props", is_flag=True, help="Skip the log's own [[properties]].")
def replay_cmd(
    log: Path,
    save: Path | None,
    serve: bool,
    connect: str | None,
    no_verify: bool,
    timing: bool,
    window_ms: int,
    quiet: bool,
    props_files: tuple[Path, ...],
    no_log_props: bool,
) -> None:
    """Replay LOG in Rerun: the robot in its maze and the kernel on one clock.

    \b
    Examples:
      yamabico replay logs/maze-s0.mcap                  # spawn the viewer
      yamabico replay logs/maze-s0.mcap --save maze.rrd  # then: rerun maze.rrd
      yamabico replay logs/maze-s0.mcap --serve          # web viewer on 127.0.0.1
    """
    from yamabico.cli.propcheck import load_files

    props = load_files(props_files)
    chosen = plan(log, save=save, serve=serve, connect=connect)
    try:
        if chosen.notice:
            click.echo(chosen.notice, err=True)
        result = replay_log(
            log,
            chosen.target,
            check=not no_verify,
            window_ms=window_ms,
            timing=timing,
            props=props,
            log_props=not no_log_props,
        )
        if not quiet:
            click.echo(_summary(result, chosen.target.describe()))
        if chosen.serve is not None:
            viewer = serve_web(chosen.serve)
            click.echo(f"serving the web viewer at {viewer.url} (Ctrl-C stops it)")
            viewer.wait()
    finally:
        if chosen.temporary is not None:
            shutil.rmtree(chosen.temporary, ignore_errors=True)
