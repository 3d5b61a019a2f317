"""Record a fuzz scenario (a counterexample's ``.toml``) like any other scenario.

``yamabico record counterexample-<hash>.toml`` runs the generated machine again,
with another seed or duration if asked, so a user can vary a counterexample. A
counterexample of ``yamabico explore`` carries an ``[explore] schedule`` (the
deviations from the default schedule): it is replayed through a
``ScheduleChooser``, as ``reproduce`` replays it, so the recording shows the
failing schedule and not the default one.
"""

from __future__ import annotations

import json
from pathlib import Path

from yamabico.fuzz.budget import LivelockError, RunDidNotEnd, bounded
from yamabico.fuzz.reproduce import fuzz_schedule
from yamabico.fuzz.scenario import build_machine, parse_scenario
from yamabico.kernel.choice import ScheduleChooser
from yamabico.sim.recording import Summary, counting_sink
from yamabico.sim.starttime import DEFAULT_START_TIME_NS
from yamabico.trace.writer import McapWriter, interrupt_guard


def record_fuzz(
    text: str,
    seed: int,
    path: Path,
    *,
    duration_us: int | None = None,
    foxglove: bool = True,
) -> Summary:
    """Run the fuzz scenario ``text`` with ``seed`` and record it to ``path`` (MCAP times
    from the default start time; ``/foxglove/log`` unless ``foxglove=False``)."""
    scenario = parse_scenario(text)
    until = scenario.until_us if duration_us is None else duration_us
    schedule = fuzz_schedule(text, f"the fuzz scenario {scenario.name}")
    extra = {"duration_us": str(until)}
    if schedule is not None:  # named in the log as explore's counterexamples name it
        extra["schedule"] = json.dumps([list(d) for d in schedule])
    with McapWriter(
        path,
        scenario_name=scenario.name,
        scenario_text=text,
        seed=seed,
        extra_metadata=extra,
        start_time_ns=DEFAULT_START_TIME_NS,
    ) as writer:
        counting = counting_sink(writer, foxglove=foxglove, start_time_ns=DEFAULT_START_TIME_NS)
        machine = build_machine(scenario, seed=seed, sink=bounded(counting, scenario.max_events))
        if schedule is not None:
            machine.chooser = ScheduleChooser(schedule)
        with interrupt_guard(lambda: machine.stop("interrupted")):
            try:
                reason = machine.run(until, max_events=scenario.max_events)
            except RunDidNotEnd as exc:  # the log so far is kept: it shows the loop
                # Under its temporary name, as after any kernel bug (trace/writer.py):
                # it is not the run that was asked for.
                raise LivelockError(
                    f"the run {exc.what} (at seq {exc.seq}, "
                    f"t={exc.t_us} us); the log so far is in {writer.part_path}"
                ) from None
        return Summary(
            path=path,
            reason=reason,
            t_end_us=machine.now_us,
            events=machine.events_emitted,
            messages=counting.messages,
            occupancy=machine.occupancy(),
        )
