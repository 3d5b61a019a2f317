"""``yamabico replay LOG``: open a recorded run in Rerun, scrubbable event by event.

With no flag it spawns the Rerun viewer; where no display is available it says
so in one line and writes ``LOG`` with the suffix ``.rrd`` instead. ``--save``
writes an ``.rrd`` file, ``--connect`` streams to a running viewer, ``--serve``
hosts the web viewer on 127.0.0.1 only (``--port`` chooses its port) and prints
its URL; SIGTERM, SIGHUP and Ctrl-C stop it and remove its temporary folder.
No ``.rrd`` is ever written over the log, nor over an existing file without
``--force``.

Exit codes: 0 replayed (violations are shown in the recording, not as a
failure: ``yamabico verify`` is the audit's exit code), 2 a file that is not a
readable yamabico log, or a viewer that cannot be started or reached; 128 + the
signal's number when SIGTERM or SIGHUP stopped the web viewer.
"""

from __future__ import annotations

import shutil
import signal
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from types import FrameType
from typing import Any

import click
from rich.console import Console
from rich.markup import escape
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

from yamabico.cli.options import force_option, json_option, quiet_option
from yamabico.cli.textout import count, echo_json, seconds, show
from yamabico.replay import ReplayResult, plan, replay_log, serve_web

#: The signals that stop ``--serve`` as Ctrl-C does (a service manager's, a closed terminal's).
STOP_SIGNALS = (signal.SIGTERM, signal.SIGHUP)


class Stopped(Exception):
    """A stop signal arrived."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


@contextmanager
def stop_signals_raise() -> Iterator[None]:
    """While the block runs, SIGTERM and SIGHUP raise :class:`Stopped` (so ``finally`` runs)."""

    def handler(signum: int, frame: FrameType | None) -> None:
        raise Stopped(signum)

    try:
        previous = {sig: signal.signal(sig, handler) for sig in STOP_SIGNALS}
    except ValueError:  # not the main thread: nothing to install
        yield
        return
    try:
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)


def _summary(result: ReplayResult, where: str) -> str:
    status = "complete" if result.complete else f"incomplete ({result.problem})"
    text = f"replayed {count(result.events)} events, {seconds(result.t_end_us)} of virtual time"
    text += f" ({status}); {where}"
    report = result.report
    if report is not None:
        if report.ok:
            text += "; every invariant holds"
        else:
            text += f"; {len(report.failed)} invariant(s) failed: {', '.join(report.failed)}"
            text += f" ({count(result.violations)} shown under /verify/violations)"
    props = result.properties
    if props is not None and props.results:
        if props.ok:
            text += f"; every property holds ({len(props.results)})"
        else:
            text += f"; {len(props.failed)} property(ies) failed: {', '.join(props.failed)}"
    return text


def result_obj(result: ReplayResult, where: str) -> dict[str, Any]:
    """``replay --json``: what the replay did (shape in docs/scripting.md)."""
    report = result.report
    return {
        "events": result.events,
        "messages": result.messages,
        "complete": result.complete,
        "problem": result.problem,
        "t_end_us": result.t_end_us,
        "output": where,
        "verified": report is not None,
        "ok": None if report is None else report.ok,
        "failed": [] if report is None else report.failed,
        "violations": result.violations,
        "nodes": result.nodes,
        "edges": result.edges,
    }


def err_console() -> Console:
    """Where the progress bar goes (a function, so tests can give it a terminal)."""
    return Console(stderr=True)


def _replay(
    log: Path, run: Callable[[Callable[[int], None] | None], ReplayResult], quiet: bool
) -> ReplayResult:
    """Run the replay under a bar over the log's records, on a terminal."""
    err = err_console()
    if quiet or not err.is_terminal:
        return run(None)
    with Progress(
        TextColumn(f"replaying {escape(str(log))}"),
        BarColumn(),
        TextColumn("{task.completed:,.0f} records"),
        TimeElapsedColumn(),
        console=err,
        transient=True,
    ) as bar:
        task = bar.add_task("replay", total=None)
        return run(lambda n: bar.update(task, completed=n))


@click.command("replay")
@click.argument("log", type=click.Path(path_type=Path))
@click.option(
    "--save",
    type=click.Path(dir_okay=False, path_type=Path),
    metavar="PATH.rrd",
    help="Write the recording to this .rrd file.",
)
@force_option
@click.option("--serve", is_flag=True, help="Host the web viewer on 127.0.0.1 and print its URL.")
@click.option(
    "--port",
    type=click.IntRange(min=1, max=65535),
    default=None,
    help="With --serve: the web viewer's port (default: a free one).",
)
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
@click.option(
    "--props",
    "props_files",
    multiple=True,
    type=click.Path(dir_okay=False, path_type=Path),
    help="Show these properties' violations and pass/fail tracks (repeatable).",
)
@click.option("--no-log-props", is_flag=True, help="Skip the log's own [[properties]].")
@json_option
@quiet_option
@click.pass_context
def replay_cmd(
    ctx: click.Context,
    log: Path,
    save: Path | None,
    force: bool,
    serve: bool,
    port: int | None,
    connect: str | None,
    no_verify: bool,
    timing: bool,
    window_ms: int,
    as_json: bool,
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
    if port is not None and not serve:
        raise click.UsageError("--port needs --serve")
    chosen = plan(log, save=save, serve=serve, connect=connect, force=force)
    viewer = None
    try:
        with stop_signals_raise():
            if chosen.notice:
                click.echo(f"warning: {chosen.notice}", err=True)
            result = _replay(
                log,
                lambda on_progress: replay_log(
                    log,
                    chosen.target,
                    check=not no_verify,
                    window_ms=window_ms,
                    on_progress=on_progress,
                    timing=timing,
                    props=props,
                    log_props=not no_log_props,
                ),
                quiet,
            )
            for note in result.notes:
                click.echo(f"note: {note}", err=True)
            if as_json:
                echo_json(result_obj(result, chosen.target.describe()))
            elif not quiet:
                show(_summary(result, chosen.target.describe()), markup=False)
            if chosen.serve is not None:
                viewer = serve_web(chosen.serve, web_port=port)
                # With --json, stdout holds the one JSON object: the URL goes to stderr.
                click.echo(f"serving the web viewer at {viewer.url} (Ctrl-C stops it)", err=as_json)
                viewer.wait()
    except Stopped as stop:
        ctx.exit(128 + stop.signum)
    finally:
        if viewer is not None:
            viewer.stop()
        if chosen.temporary is not None:
            shutil.rmtree(chosen.temporary, ignore_errors=True)
