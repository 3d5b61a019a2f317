"""Record a scenario to MCAP: the kernel's events beside the simulator's channels.

The log holds ``/rcs/events`` (every kernel event) and, for a robot scenario,
``/sim/world``, ``/sim/pose``, ``/sim/sonar``, ``/sim/motion`` (and
``/sim/obstacles`` when there are moving obstacles), all on the same virtual
clock; unless ``foxglove=False``, also Foxglove's well-known channels
(``/foxglove/log`` for every run, ``/foxglove/scene``, ``/foxglove/tf`` and
``/foxglove/pose`` for a robot scenario: ``yamabico.sim.foxglove``). MCAP times start
at the scenario's ``start_time``. Ctrl-C or SIGTERM stops the machine at an event
boundary, so the file ends with ``run_end`` reason ``"interrupted"``. The same
scenario, seed and options give the same bytes.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import msgspec

from yamabico.sim.build import build
from yamabico.sim.channels import MOTION, OBSTACLES, POSE, SONAR, WORLD, Observer, schema
from yamabico.sim.foxglove import FoxgloveScene
from yamabico.sim.scenario import Scenario
from yamabico.trace.events import Event, MsgSend
from yamabico.trace.foxglove import FoxgloveLog
from yamabico.trace.records import R_MSG_SEND, count_code
from yamabico.trace.sink import EventSink
from yamabico.trace.writer import McapWriter, interrupt_guard


@dataclass(slots=True)
class Summary:
    """What a recording did."""

    path: Path
    reason: str
    t_end_us: int
    events: int = 0
    messages: int = 0
    occupancy: dict[str, float] = field(default_factory=dict)


class Watch(Protocol):
    """Sees every event and sample as it is recorded (properties checked online)."""

    def event(self, event: Event) -> None:
        """One kernel event, after it is written."""

    def sample(self, topic: str, t_us: int, obj: msgspec.Struct) -> None:
        """One simulator sample, after it is written."""

    def attach(self, stop: Callable[[str], None]) -> None:
        """Be given the machine's ``stop(reason)``, to end the run early."""


class _Watched:
    """The sink and observer of a watched recording: write, then show the watch."""

    def __init__(self, sink: EventSink, observer: Observer | None, watch: Watch) -> None:
        self.sink, self.observer, self.watch = sink, observer, watch

    def emit(self, event: Event) -> None:
        self.sink.emit(event)
        self.watch.event(event)

    def sample(self, topic: str, t_us: int, obj: msgspec.Struct) -> None:
        if self.observer is not None:
            self.observer.sample(topic, t_us, obj)
        self.watch.sample(topic, t_us, obj)


class CountingSink:
    """A sink in front of the writer that counts the messages sent.

    The kernel hands it batches of records, which it counts and passes on as
    batches; ``emit`` serves callers with one event at a time (the fuzzer's budget,
    a watched recording).
    """

    def __init__(self, writer: McapWriter, sink: FoxgloveLog | None = None) -> None:
        """``sink``: where the events go on to (default: ``writer`` itself)."""
        self.writer = writer
        target = writer if sink is None else sink
        self._emit = target.emit
        self._emit_batch = target.emit_batch
        self.messages = 0

    def emit(self, event: Event) -> None:
        if type(event) is MsgSend:
            self.messages += 1
        self._emit(event)

    def emit_batch(self, seq: int, records: list[Any]) -> None:
        self.messages += count_code(records, R_MSG_SEND)
        self._emit_batch(seq, records)


def counting_sink(writer: McapWriter, *, foxglove: bool, start_time_ns: int) -> CountingSink:
    """The recorder's sink: counts messages; writes ``/foxglove/log`` too if asked."""
    if not foxglove:
        return CountingSink(writer)
    return CountingSink(writer, FoxgloveLog(writer, start_time_ns))


class _ChannelWriter:
    """The simulator's observer: each sample becomes a message on its channel."""

    def __init__(self, writer: McapWriter, also: Observer | None = None) -> None:
        self.writer = writer
        self.also = also

    def sample(self, topic: str, t_us: int, obj: msgspec.Struct) -> None:
        self.writer.write_channel(topic, t_us, obj)
        if self.also is not None:
            self.also.sample(topic, t_us, obj)


def record(
    scenario: Scenario,
    seed: int,
    path: str | Path,
    *,
    duration_us: int | None = None,
    on_progress: Callable[[int], None] | None = None,
    foxglove: bool = True,
    watch: Watch | None = None,
    extra_metadata: Mapping[str, str] | None = None,
) -> Summary:
    """Run ``scenario`` with ``seed`` to ``duration_us`` (default: its own), writing ``path``;
    ``foxglove=False`` leaves out the Foxglove channels. ``watch`` sees every event and
    sample as it is written, and may stop the run. ``extra_metadata`` is added to the
    log's metadata (a counterexample's schedule)."""
    until = scenario.duration_us if duration_us is None else duration_us
    out = Path(path)
    extra = {"duration_us": str(until), "description": scenario.description}
    extra.update(extra_metadata or {})
    with McapWriter(
        out,
        scenario_name=scenario.name,
        scenario_text=scenario.text,
        seed=seed,
        extra_metadata=extra,
        start_time_ns=scenario.start_time_ns,
    ) as writer:
        observer = None
        if scenario.world is not None:
            topics = [WORLD, POSE, SONAR, MOTION] + (
                [OBSTACLES] if scenario.world.obstacles else []
            )
            for topic in topics:
                writer.add_channel(topic, schema(topic))
            scene = FoxgloveScene(writer, scenario.start_time_ns) if foxglove else None
            observer = _ChannelWriter(writer, scene)
        counting = counting_sink(writer, foxglove=foxglove, start_time_ns=scenario.start_time_ns)
        if watch is None:
            run = build(scenario, seed, sink=counting, observer=observer, on_tick=on_progress)
        else:
            both = _Watched(counting, observer, watch)
            run = build(scenario, seed, sink=both, observer=both, on_tick=on_progress)
            watch.attach(run.machine.stop)
        with interrupt_guard(lambda: run.machine.stop("interrupted")):
            reason = run.machine.run(until)
        m = run.machine
        return Summary(
            path=out,
            reason=reason,
            t_end_us=m.now_us,
            events=m.events_emitted,
            messages=counting.messages,
            occupancy=m.occupancy(),
        )
