"""``yamabico export LOG --perfetto OUT.pftrace``: the kernel's timeline for Perfetto's UI.

The trace is written beside ``OUT`` under a temporary name and renamed into place when
complete, so an interrupted export never leaves half a file under the name asked for.
``OUT`` may not be ``LOG`` itself, and an existing ``OUT`` is replaced only with
``--force``. Violations come from the verifier, which reads the log in a second process
while this one writes the trace (as the replay's audit does); the violations are added at
the end of the trace (Perfetto sorts by time). ``--no-verify`` skips it.

Exit codes: 0 exported, 2 bad input (not a log, an output that would overwrite).
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Iterator
from pathlib import Path

import click

from yamabico.cli.options import force_option, json_option, quiet_option
from yamabico.cli.textout import echo_json
from yamabico.export.perfetto import ExportSummary, Mark, export_perfetto
from yamabico.outputs import atomic_path, check_output
from yamabico.trace.reader import open_log


def violation_marks(log: str) -> list[Mark]:
    """The violations the verifier keeps, as the replay words them (run in a child)."""
    from yamabico.verify.api import verify_log

    out = []
    for result in verify_log(log).invariants:
        for v in result.violations:
            who = v.pu if v.pid is None else f"{v.pu}/{v.pid}"
            out.append(Mark(v.t, v.pu, v.pid, f"[{result.id}] {who}: {v.message}"))
    return out


def _write(log: Path, out: Path, *, verify: bool, window_ms: int) -> ExportSummary:
    if not verify:
        return _write_with(log, out, iter(()), window_ms)
    # "spawn": a fresh interpreter, whatever this process holds.
    pool = multiprocessing.get_context("spawn").Pool(1)
    try:
        pending = pool.apply_async(violation_marks, (os.fspath(log),))

        def marks() -> Iterator[Mark]:
            yield from pending.get()

        return _write_with(log, out, marks(), window_ms)
    finally:
        # close and join, not terminate: a pool killed while its task runs leaks its
        # semaphores, and Python's resource tracker then warns on stderr (a second line
        # after a one-line error); the task stops where the log stops anyway.
        pool.close()
        pool.join()


def _write_with(log: Path, out: Path, marks: Iterator[Mark], window_ms: int) -> ExportSummary:
    with atomic_path(out) as tmp, tmp.open("wb") as f:
        return export_perfetto(log, f, marks=marks, window_ms=window_ms)


@click.command("export")
@click.argument("log", type=click.Path(path_type=Path))
@click.option(
    "--perfetto",
    "perfetto_out",
    type=click.Path(dir_okay=False, path_type=Path),
    metavar="OUT.pftrace",
    required=True,
    help="Write a Perfetto trace (open it at ui.perfetto.dev).",
)
@force_option
@click.option("--no-verify", is_flag=True, help="Do not audit the log (no violation instants).")
@click.option(
    "--window-ms",
    type=click.IntRange(min=1),
    default=1000,
    show_default=True,
    help="Sliding window of the occupancy counters [ms], as the verifier's.",
)
@json_option
@quiet_option
def export_cmd(
    log: Path,
    perfetto_out: Path,
    force: bool,
    no_verify: bool,
    window_ms: int,
    as_json: bool,
    quiet: bool,
) -> None:
    """Export LOG for another viewer: --perfetto OUT.pftrace.

    \b
    Examples:
      yamabico export logs/maze-s0.mcap --perfetto maze.pftrace
      yamabico export logs/maze-s0.mcap --perfetto maze.pftrace --force --no-verify
    """
    with open_log(log) as reader:  # a one-line error now if LOG is no log
        notes = reader.notes
    check_output(perfetto_out, inputs=[log], suffixes=(".pftrace",), force=force, what="--perfetto")
    s = _write(log, perfetto_out, verify=not no_verify, window_ms=window_ms)
    for note in notes:  # (after the events: an error stays the only line)
        click.echo(f"note: {note}", err=True)
    if as_json:
        data = {
            "output": str(perfetto_out),
            "events": s.events,
            "packets": s.packets,
            "process_tracks": s.process_tracks,
            "thread_tracks": s.thread_tracks,
            "counter_tracks": s.counter_tracks,
            "slices": s.slices,
            "flows": s.flows,
            "flows_ended": s.flows_ended,
            "instants": s.instants,
            "complete": s.complete,
            "problem": s.problem,
        }
        echo_json(data)
        return
    if quiet:
        return
    status = "complete" if s.complete else f"incomplete ({s.problem})"
    click.echo(
        f"exported {s.events:,} events ({status}) to {perfetto_out}: "
        f"{s.process_tracks} PU tracks, {s.thread_tracks} process tracks, "
        f"{s.slices:,} running slices, {s.flows:,} message flows, {s.instants:,} instants"
    )
