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

import json
import multiprocessing
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

import click

from yamabico.errors import YamabicoError
from yamabico.export.perfetto import ExportSummary, Mark, export_perfetto
from yamabico.trace.reader import open_log


def check_output(out: Path, inputs: list[Path], force: bool) -> None:
    """A one-line error when writing ``out`` would lose data or cannot work."""
    folder = out.parent if str(out.parent) else Path(".")
    if not folder.is_dir():
        raise YamabicoError(f"output folder {folder} does not exist")
    if out.is_dir():
        raise YamabicoError(f"output {out} is a folder; give a file name such as {out}/run.pftrace")
    for src in inputs:
        if out.exists() and src.exists() and os.path.samefile(out, src):
            raise YamabicoError(f"output {out} is the input log; choose another name")
    if out.exists() and not force:
        raise YamabicoError(f"output {out} exists; pass --force to replace it")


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
    with multiprocessing.get_context("spawn").Pool(1) as pool:
        pending = pool.apply_async(violation_marks, (os.fspath(log),))

        def marks() -> Iterator[Mark]:
            yield from pending.get()

        return _write_with(log, out, marks(), window_ms)


def _write_with(log: Path, out: Path, marks: Iterator[Mark], window_ms: int) -> ExportSummary:
    fd, tmp = tempfile.mkstemp(prefix=f".{out.name}.", suffix=".partial", dir=out.parent or ".")
    try:
        with os.fdopen(fd, "wb") as f:
            summary = export_perfetto(log, f, marks=marks, window_ms=window_ms)
        mask = os.umask(0)
        os.umask(mask)
        os.chmod(tmp, 0o666 & ~mask)  # mkstemp makes it private; a trace is a normal file
        os.replace(tmp, out)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return summary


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
@click.option("--force", is_flag=True, help="Replace OUT if it exists.")
@click.option("--no-verify", is_flag=True, help="Do not audit the log (no violation instants).")
@click.option(
    "--window-ms",
    type=click.IntRange(min=1),
    default=1000,
    show_default=True,
    help="Sliding window of the occupancy counters [ms], as the verifier's.",
)
@click.option("--json", "as_json", is_flag=True, help="Print the summary as JSON.")
def export_cmd(
    log: Path,
    perfetto_out: Path,
    force: bool,
    no_verify: bool,
    window_ms: int,
    as_json: bool,
) -> None:
    """Export LOG for another viewer: --perfetto OUT.pftrace.

    \b
    Examples:
      yamabico export logs/maze-s0.mcap --perfetto maze.pftrace
      yamabico export logs/maze-s0.mcap --perfetto maze.pftrace --force --no-verify
    """
    open_log(log).close()  # a one-line error now if LOG is no log
    check_output(perfetto_out, [log], force)
    s = _write(log, perfetto_out, verify=not no_verify, window_ms=window_ms)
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
        click.echo(json.dumps(data, indent=2))
        return
    status = "complete" if s.complete else f"incomplete ({s.problem})"
    click.echo(
        f"exported {s.events:,} events ({status}) to {perfetto_out}: "
        f"{s.process_tracks} PU tracks, {s.thread_tracks} process tracks, "
        f"{s.slices:,} running slices, {s.flows:,} message flows, {s.instants:,} instants"
    )
