"""Task sets run through the kernel: processes driven by alarms, with ``Compute`` bodies."""

from __future__ import annotations

from collections.abc import Generator, Sequence
from dataclasses import dataclass
from typing import Any

from yamabico.kernel import SVC, Alarm, Compute, Context, CostModel, Machine, Wait
from yamabico.timing import Declared, TimingReport, TimingSpec, timing
from yamabico.trace import ListSink
from yamabico.trace.events import Event

UNIT_US = 1000  # one time unit of a textbook task set [us]
#: The textbooks' zero-overhead processor, as near as RCS allows: every SVC costs 1 us
#: (the kernel's floor, so that no loop takes no time) and a context switch nothing.
BARE = CostModel(
    wait_us=1, send_us=1, send_per_byte_us=0, compute_us=1, alarm_us=1, io_us=1, switch_us=0
)


def periodic(ctx: Context) -> Generator[SVC, Any, None]:
    """A job: re-arm the cycle-time alarm, compute, wait for the next alarm.

    The alarm is the job's first SVC, asked for ``period - lead`` where ``lead`` is the
    time from the release to the alarm taking effect when nothing interferes (the
    dispatch and the alarm's own cost): the highest-priority process is then released
    exactly every period; a lower one, delayed by interference, later (sporadic).
    """
    period, compute, lead = ctx.params["period_us"], ctx.params["compute_us"], ctx.params["lead"]
    extra = ctx.params.get("overrun", {})  # job number -> extra compute [us]
    n = 0
    while True:
        yield Alarm(period - lead, b"\x00")
        yield Compute(compute + extra.get(n, 0))
        n += 1
        yield Wait()


def alarm_separation_us(period_us: int, costs: CostModel) -> int:
    """The least time between two messages of ``periodic``'s alarm [us].

    The alarm is relative, asked for ``period - lead`` when the job's alarm SVC takes
    effect; ``lead`` counts the dispatch's switch. A message that came while the job
    was still open is handed over by the job's ``wait`` with no dispatch, so its alarm
    takes effect ``switch_us`` sooner than the lead allowed for: the next message can
    come ``switch_us`` less than the period after it (docs/timing.md). Interference
    and queueing only make it later.
    """
    return period_us - costs.switch_us


def job_cost(costs: CostModel) -> int:
    """What one job costs besides its ``Compute`` time [us]."""
    return costs.switch_us + costs.alarm_us + costs.compute_us + costs.wait_us


@dataclass(frozen=True)
class Run:
    """A recorded run and its timing report."""

    events: list[Event]
    report: TimingReport

    def proc(self, name: str) -> Any:
        """The report's row of process ``name``."""
        return next(p for p in self.report.processes if p.name == name)


def run_set(
    tasks: Sequence[tuple[int, int]],
    *,
    costs: CostModel = BARE,
    until_units: int = 200,
    declare: bool = True,
    deadlines: Sequence[int | None] | None = None,
    overrun: dict[int, int] | None = None,
    overrun_task: int = -1,
    wcet_slack_us: int = 0,
) -> Run:
    """Run ``tasks`` ((C, T) in units, highest priority first) on one PU; analyse the log.

    Each process is declared with WCET = C + its RCS costs and a minimum inter-arrival
    time T - ``switch_us`` (``alarm_separation_us``), as the scenario's ``[timing]``
    table would do it.
    """
    sink = ListSink()
    m = Machine(seed=0, sink=sink)
    m.add_pu("cpu", costs=costs)
    declared = {}
    for i, (c, t) in enumerate(tasks):
        name = f"T{i + 1}"
        params: dict[str, Any] = {
            "period_us": t * UNIT_US,
            "compute_us": c * UNIT_US,
            "lead": costs.switch_us + costs.alarm_us,
        }
        if overrun is not None and i == (overrun_task % len(tasks)):
            params["overrun"] = overrun
        m.add_process("cpu", i + 1, name, periodic, priority=200 - i, params=params)
        deadline = None if deadlines is None else deadlines[i]
        declared[name] = Declared(
            wcet_us=c * UNIT_US + job_cost(costs) + wcet_slack_us,
            min_interarrival_us=alarm_separation_us(t * UNIT_US, costs),
            deadline_us=None if deadline is None else deadline * UNIT_US,
        )
    m.run(until_us=until_units * UNIT_US)
    spec = TimingSpec(declared if declare else {}, switch_us={"cpu": costs.switch_us})
    return Run(sink.events, timing(sink.events, spec))
