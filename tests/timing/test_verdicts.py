"""Each verdict of the analysis, failing on a planted fault and passing once repaired."""

from __future__ import annotations

from collections.abc import Generator
from typing import Any

from tests.timing.helpers import alarm_separation_us, job_cost, periodic, run_set
from yamabico.kernel import SVC, Alarm, Compute, Context, CostModel, Machine, Wait
from yamabico.timing import Declared, TimingSpec, timing
from yamabico.timing.report import (
    NO_MODEL,
    OK,
    UNSCHEDULABLE,
    VIOLATION,
    ProcessResult,
    TimingReport,
)
from yamabico.trace import ListSink
from yamabico.trace.events import Event


def ticking(ctx: Context) -> Generator[SVC, Any, None]:
    """Every 10 ms: compute ``us`` (one job of ``stuck_us`` at job ``stuck_at``)."""
    n = 0
    while True:
        yield Alarm(10_000 - 80, b"\x00")
        yield Compute(ctx.params["stuck_us"] if n == ctx.params.get("stuck_at") else 1_000)
        n += 1
        yield Wait()


def idle(ctx: Context) -> Generator[SVC, Any, None]:
    """Only ever waits: released once, at boot."""
    while True:
        yield Wait()


def record(stuck_at: int | None, stuck_us: int = 1_000, until_us: int = 100_000) -> list[Event]:
    sink = ListSink()
    m = Machine(seed=0, sink=sink)
    m.add_pu("cpu")
    m.add_process(
        "cpu", 1, "TICK", ticking, priority=5, params={"stuck_at": stuck_at, "stuck_us": stuck_us}
    )
    m.run(until_us=until_us)
    return sink.events


def judge(events: list[Event], **declared: Declared) -> TimingReport:
    return timing(events, TimingSpec(declared))


TICK = Declared(wcet_us=1_160, min_interarrival_us=10_000)


def test_a_job_still_open_past_its_bound_is_a_violation() -> None:
    stuck = judge(record(stuck_at=5, stuck_us=10**8), TICK=TICK).processes[0]
    assert stuck.open_age_us is not None and stuck.verdict == VIOLATION
    assert "still open" in stuck.why and stuck.verdict_seq is not None
    assert judge(record(stuck_at=None), TICK=TICK).processes[0].verdict == OK


def test_a_busy_period_longer_than_the_busy_window_is_a_violation() -> None:
    """(2, 5), (4, 7) ms: T2's response exceeds its period, its later jobs merge
    messages; declared honestly they stay within the busy window L."""
    run = run_set([(2, 5), (4, 7)], until_units=70)
    t2 = run.proc("T2")
    assert t2.merged > 0 and t2.verdict == OK
    low = {
        "T1": Declared(wcet_us=2_003, min_interarrival_us=5_000),
        "T2": Declared(wcet_us=3_000, min_interarrival_us=7_000),
    }
    t2 = next(
        p
        for p in timing(run.events, TimingSpec(low, switch_us={"cpu": 0})).processes
        if p.name == "T2"
    )
    assert t2.verdict == VIOLATION and "several messages" in t2.why


def test_a_process_below_one_without_a_model_has_none() -> None:
    sink = ListSink()
    m = Machine(seed=0, sink=sink)
    m.add_pu("cpu")
    params = {"period_us": 10_000, "compute_us": 1_000, "lead": 80}
    m.add_process("cpu", 1, "HIGH", idle, priority=9)
    m.add_process("cpu", 2, "LOW", periodic, priority=1, params=params)
    m.run(until_us=100_000)
    by = {p.name: p for p in timing(sink.events).processes}
    assert by["HIGH"].verdict == NO_MODEL  # released only at boot
    assert by["LOW"].verdict == NO_MODEL and by["LOW"].bound_us is None
    # repaired: HIGH declared, LOW gets its bound
    declared = {"HIGH": Declared(wcet_us=100, min_interarrival_us=10_000)}
    by = {p.name: p for p in timing(sink.events, TimingSpec(declared)).processes}
    assert by["LOW"].verdict == OK and by["LOW"].bound_us is not None


def test_an_observed_model_allows_the_job_still_open_at_the_end() -> None:
    """(4, 8), (3, 18), (3, 4) ms, U = 1.42: T3's own alarm comes back before its job
    ends, so its second job never goes to wait. The model observed from the run must
    count what that job has executed already: with only the finished job's execution
    as WCET, the bound (55,048 us) was less than the open job's age."""
    run = run_set([(4, 8), (3, 18), (3, 4)], until_units=120, declare=False)
    t3 = run.proc("T3")
    assert t3.open_age_us is not None and t3.exec_max_us is not None
    assert t3.wcet_us is not None and t3.wcet_us > t3.exec_max_us
    assert t3.verdict == UNSCHEDULABLE and "still open" in t3.why
    # a set the processor keeps up with ends with no long open job: the WCET is the
    # longest finished job's, as before
    ok = run_set([(1, 4), (2, 6), (3, 10)], until_units=120, declare=False)
    for p in ok.report.processes:
        assert p.verdict == OK and p.wcet_us == p.exec_max_us, (p.name, p.why)


def test_a_relative_alarm_merged_into_a_job_comes_one_switch_early() -> None:
    """LOW's job at 11,320 us is preempted by HIGH; its next alarm message (14,320 us)
    comes while the job is still open, and the job's ``wait`` hands it over at
    14,330 us without a dispatch: the alarm it re-arms takes effect 30 us (the switch)
    sooner than its lead allowed for, and the next message comes 2,980 us later.
    Declared as a period apart, that is a violation; T - switch_us is what RCS's
    relative alarm guarantees, and the analysis accepts it."""
    costs = CostModel()
    sink = ListSink()
    m = Machine(seed=0, sink=sink)
    m.add_pu("cpu", costs=costs)
    for pid, (name, compute, period) in enumerate(
        [("HIGH", 2_160, 11_620), ("LOW", 500, 3_000)], start=1
    ):
        params = {"period_us": period, "compute_us": compute, "lead": 80}
        m.add_process("cpu", pid, name, periodic, priority=10 - pid, params=params)
    m.run(until_us=30_000)
    high = Declared(wcet_us=2_160 + job_cost(costs), min_interarrival_us=11_620)

    def low(mit: int) -> ProcessResult:
        declared = Declared(wcet_us=500 + job_cost(costs), min_interarrival_us=mit)
        report = timing(sink.events, TimingSpec({"HIGH": high, "LOW": declared}))
        return next(p for p in report.processes if p.name == "LOW")

    naive = low(3_000)
    assert naive.verdict == VIOLATION and "2980 us < 3000 us" in naive.why
    assert naive.merged >= 1
    right = low(alarm_separation_us(3_000, costs))
    assert right.verdict == OK and right.busy_bound_us is not None
    # the job of two messages is a busy period of LOW, within the busy window L
    assert right.resp_max_us is not None and right.resp_max_us <= right.busy_bound_us
