"""Explore a generated machine: the ``.toml`` counterexamples that ``yamabico fuzz`` writes.

A fuzz-form scenario (``[kernel] form = "fuzz-1"``, docs/fuzzing.md) describes a
whole kernel-only machine; ``yamabico record`` accepts it, and so does ``yamabico
explore``: the machine is built as the fuzzer builds it, with the explorer's
chooser installed. Its choice points are the kernel's own (ties between PUs); the
fuzz form declares no latency ranges or faults.

A failure is written as the scenario's text with an ``[explore] schedule`` table
(the fuzz form's reader ignores tables it does not know) and a log recorded under
that schedule, which ``yamabico replay`` and ``verify`` open like any other and
``yamabico reproduce`` re-runs under the same schedule, read from the same table.
"""

from __future__ import annotations

import json
import os
import tomllib
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from yamabico.explore.run import Target
from yamabico.explore.scenario import (
    SOURCE,
    CounterexampleFiles,
    with_schedule,
    write_schedule_text,
)
from yamabico.fuzz.reproduce import fuzz_schedule
from yamabico.fuzz.scenario import FuzzScenario, build_machine, parse_scenario
from yamabico.kernel import Chooser, Machine
from yamabico.kernel.choice import ScheduleChooser
from yamabico.sim.recording import counting_sink
from yamabico.sim.starttime import DEFAULT_START_TIME_NS
from yamabico.trace.sink import ListSink
from yamabico.trace.writer import McapWriter


@dataclass(frozen=True, slots=True)
class FuzzBuild:
    """Builds a generated machine for a sink and a chooser (plain data: picklable)."""

    scenario: FuzzScenario
    seed: int
    until_us: int

    def __call__(self, sink: ListSink, chooser: Chooser) -> tuple[Machine, int, int | None]:
        """The machine, its chooser installed; run it until ``until_us``."""
        m = build_machine(self.scenario, seed=self.seed, sink=sink)
        m.chooser = chooser
        return m, self.until_us, self.scenario.max_events


def has_schedule(text: str) -> bool:
    """Whether the text already replays a schedule (an ``[explore]`` table)."""
    try:
        return "explore" in tomllib.loads(text)
    except tomllib.TOMLDecodeError:
        return False


def fuzz_target(
    text: str, seed: int, duration_us: int | None = None, props: Sequence[Any] = ()
) -> Target:
    """The machine of a fuzz-form scenario, for the explorer."""
    scenario = parse_scenario(text)
    until = scenario.until_us if duration_us is None else duration_us
    return Target(scenario.name, FuzzBuild(scenario, seed, until), tuple(props))


def write_fuzz_counterexample(
    text: str,
    seed: int,
    deviations: tuple[tuple[int, int], ...],
    out_dir: str | os.PathLike[str],
    *,
    failed: tuple[str, ...],
    duration_us: int | None = None,
    force: bool = False,
) -> CounterexampleFiles:
    """Write ``DIR/<name>.toml`` and record ``DIR/<name>.mcap`` under ``deviations``."""
    ce_text = with_schedule(text, deviations)
    name, toml_path, log_path = write_schedule_text(ce_text, out_dir, force=force)
    scenario = parse_scenario(ce_text)
    until = scenario.until_us if duration_us is None else duration_us
    extra = {
        "duration_us": str(until),
        "source": SOURCE,
        "schedule": json.dumps([list(d) for d in deviations]),
        "failed": ",".join(failed),
    }
    with McapWriter(
        log_path,
        scenario_name=scenario.name,
        scenario_text=ce_text,
        seed=seed,
        extra_metadata=extra,
        start_time_ns=DEFAULT_START_TIME_NS,
    ) as writer:
        sink = counting_sink(writer, foxglove=False, start_time_ns=DEFAULT_START_TIME_NS)
        machine = build_machine(scenario, seed=seed, sink=sink)
        machine.chooser = ScheduleChooser(fuzz_schedule(ce_text) or ())  # as reproduce reads it
        machine.run(until, max_events=scenario.max_events)
    return CounterexampleFiles(log_path, toml_path, name)
