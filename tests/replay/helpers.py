"""Shared by the replay tests: small runs, recorded scenarios, and reading ``.rrd`` files back."""

from __future__ import annotations

import os
import subprocess
from collections.abc import Generator, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rerun.chunk import RrdReader

from yamabico.kernel import SVC, Alarm, Compute, Context, Machine, Send, Wait
from yamabico.replay import SaveTarget, replay_events
from yamabico.replay.core import ReplayResult
from yamabico.replay.viewer import rerun_executable
from yamabico.trace import ListSink
from yamabico.trace.events import Event


def walw(ctx: Context) -> Generator[SVC, Any, None]:
    """A parent that starts its child every cycle and passes each answer on to a server."""
    while True:
        msg = yield Wait()
        if msg.from_rcs:  # the job command, then its own alarm: a new cycle
            yield Send(ctx.children[0], b"\x00")
        else:  # the child's answer
            yield Compute(200)
            yield Send(ctx.servers[0], b"\x03\x0f")
            yield Alarm(3_000, b"\xa0")


def flw(ctx: Context) -> Generator[SVC, Any, None]:
    """A child that answers its parent (learned from the message) after some work."""
    while True:
        msg = yield Wait()
        yield Compute(300)
        yield Send(msg.sender, b"\x00\x01\x02\x03")


def sonar(ctx: Context) -> Generator[SVC, Any, None]:
    """A server that only takes requests."""
    while True:
        yield Wait()
        yield Compute(100)


def small_machine(sink: ListSink, seed: int = 0) -> Machine:
    """Two PUs and a link: WALW and FLW on ``brain``, SONAR on ``sonar``."""
    m = Machine(seed=seed, sink=sink)
    m.add_pu("brain")
    m.add_pu("sonar")
    m.add_link("brain", "sonar", per_msg_us=500, per_byte_us=100)
    m.add_process(
        "brain", 1, "WALW", walw, priority=20, children=[("brain", 2)], servers=[("sonar", 1)]
    )
    m.add_process("brain", 2, "FLW", flw, priority=30)
    m.add_process("sonar", 1, "SONAR", sonar, priority=50)
    m.job(1000, ("brain", 1), b"\x00")
    return m


def kernel_events(until_us: int = 50_000, seed: int = 0) -> list[Event]:
    """The events of a short run of :func:`small_machine`."""
    sink = ListSink()
    small_machine(sink, seed).run(until_us)
    return sink.events


def replay_to(
    path: Path,
    events: list[Event],
    channels: Iterable[tuple[str, int, Any]] = (),
    **kw: Any,
) -> ReplayResult:
    """Replay in-memory events (and channel messages) to an ``.rrd`` file."""
    return replay_events(lambda: iter(events), list(channels), SaveTarget(path), **kw)


def record_scenario(name: str, path: Path, duration_s: float) -> Path:
    """Record a built-in scenario for ``duration_s`` simulated seconds."""
    from yamabico.sim import builtins
    from yamabico.sim.recording import record

    record(builtins.load(name), 0, path, duration_us=round(duration_s * 1e6))
    return path


def rerun_cli(*args: str) -> subprocess.CompletedProcess[str]:
    """Run the ``rerun`` command (HOME is the tests' temporary one)."""
    return subprocess.run(
        [rerun_executable(), *args],
        capture_output=True,
        text=True,
        timeout=120,
        env=dict(os.environ),
        check=False,
    )


@dataclass
class Rrd:
    """An ``.rrd`` file read back: temporal rows per entity and static components."""

    rows: dict[str, list[dict[str, Any]]] = field(default_factory=dict)
    static: dict[str, dict[str, Any]] = field(default_factory=dict)

    def entity(self, path: str) -> list[dict[str, Any]]:
        """The rows of one entity in seq order (then the order they were logged)."""
        return self.rows.get(path, [])

    def column(self, path: str, component: str) -> list[Any]:
        """One component of every row of ``path`` that has it."""
        return [r[component] for r in self.entity(path) if r.get(component) is not None]


def read_rrd(path: Path) -> Rrd:
    """Read every chunk of the recording store of an ``.rrd`` file."""
    out = Rrd()
    for chunk in RrdReader(path).stream():
        data = chunk.to_record_batch().to_pydict()
        n = chunk.num_rows
        entity = chunk.entity_path
        if chunk.is_static:
            for key, values in data.items():
                if ":" in key and values and values[-1] is not None:
                    out.static.setdefault(entity, {})[key] = values[-1]
            continue
        rows = out.rows.setdefault(entity, [])
        for i in range(n):
            rows.append({k: v[i] for k, v in data.items()})
    for rows in out.rows.values():
        rows.sort(key=lambda r: (r.get("seq", 0), r["rerun.controls.RowId"]))
    return out


def read_blueprint(path: Path) -> dict[str, dict[str, Any]]:
    """The blueprint store of an ``.rrd`` file: blueprint entity -> component -> value."""
    reader = RrdReader(path)
    out: dict[str, dict[str, Any]] = {}
    for chunk in reader.stream(store=reader.blueprints()[0]):
        batch = chunk.to_record_batch()
        for name in batch.schema.names:
            if ":" in name:
                value = batch.column(name).to_pylist()[-1]
                out.setdefault(chunk.entity_path, {})[name] = value
    return out
