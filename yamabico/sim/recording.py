"""Record a scenario to MCAP: the kernel's events beside the simulator's channels.

The log holds ``/rcs/events`` (every kernel event) and, for a robot scenario,
``/sim/world``, ``/sim/pose``, ``/sim/sonar``, ``/sim/motion`` (and
``/sim/obstacles`` when there are moving obstacles), all on the same virtual
clock. Ctrl-C or SIGTERM stops the machine at an event boundary, so the file
ends with ``run_end`` reason ``"interrupted"``. The same scenario and seed give
the same bytes.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import msgspec

from yamabico.sim.build import build
from yamabico.sim.channels import MOTION, OBSTACLES, POSE, SONAR, WORLD, schema
from yamabico.sim.scenario import Scenario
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


class _ChannelWriter:
    """The simulator's observer: each sample becomes a message on its channel."""

    def __init__(self, writer: McapWriter) -> None:
        self.writer = writer

    def sample(self, topic: str, t_us: int, obj: msgspec.Struct) -> None:
        self.writer.write_channel(topic, t_us, obj)


def record(
    scenario: Scenario,
    seed: int,
    path: str | Path,
    *,
    duration_us: int | None = None,
    on_progress: Callable[[int], None] | None = None,
) -> Summary:
    """Run ``scenario`` with ``seed`` to ``duration_us`` (default: its own), writing ``path``."""
    until = scenario.duration_us if duration_us is None else duration_us
    out = Path(path)
    extra = {"duration_us": str(until), "description": scenario.description}
    with McapWriter(
        out,
        scenario_name=scenario.name,
        scenario_text=scenario.text,
        seed=seed,
        extra_metadata=extra,
    ) as writer:
        observer = None
        if scenario.world is not None:
            topics = [WORLD, POSE, SONAR, MOTION] + (
                [OBSTACLES] if scenario.world.obstacles else []
            )
            for topic in topics:
                writer.add_channel(topic, schema(topic))
            observer = _ChannelWriter(writer)
        run = build(scenario, seed, sink=writer, observer=observer, on_tick=on_progress)
        with interrupt_guard(lambda: run.machine.stop("interrupted")):
            reason = run.machine.run(until)
        m = run.machine
        return Summary(
            path=out,
            reason=reason,
            t_end_us=m.now_us,
            events=m.events_emitted,
            messages=m.messages_sent,
            occupancy=m.occupancy(),
        )
