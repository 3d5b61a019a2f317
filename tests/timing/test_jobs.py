"""Jobs from the trace: releases, ends, merged messages, execution net of resumptions."""

from __future__ import annotations

from collections.abc import Generator
from typing import Any

from yamabico.kernel import SVC, Alarm, Compute, Context, CostModel, Machine, Send, Wait
from yamabico.timing import Job, JobDeriver, timing
from yamabico.timing.jobs import DEFAULT_SWITCH_US
from yamabico.timing.report import NO_MODEL
from yamabico.trace import ListSink
from yamabico.trace.events import Event, MsgDeliver, State

COSTS = CostModel()  # switch 30, wait 60, compute 20 + us, alarm 50, send 80 + 8/byte


def run(build: Any, until_us: int) -> tuple[list[Event], JobDeriver, list[Job]]:
    sink = ListSink()
    m = Machine(seed=0, sink=sink)
    m.add_pu("cpu")
    build(m)
    m.run(until_us=until_us)
    jobs: list[Job] = []
    d = JobDeriver(on_job=jobs.append)
    d.feed(sink.events)
    return sink.events, d, jobs


def worker(ctx: Context) -> Generator[SVC, Any, None]:
    while True:
        yield Wait()
        yield Compute(ctx.params.get("us", 1000))


def test_the_switch_cost_is_the_kernels() -> None:
    assert COSTS.switch_us == DEFAULT_SWITCH_US


def test_boot_activation_is_a_job_that_ends_at_the_first_wait() -> None:
    events, d, jobs = run(lambda m: m.add_process("cpu", 1, "W", worker, priority=1), 10_000)
    (job,) = jobs
    boot = next(e for e in events if isinstance(e, State) and e.from_ is None)
    assert (job.release_t, job.release_seq) == (0, boot.seq)
    assert job.response_us == job.exec_us == COSTS.switch_us + COSTS.wait_us
    assert d.processes()[0].jobs == 1


def test_a_delivery_releases_a_job_that_ends_at_wait_with_an_empty_queue() -> None:
    def build(m: Machine) -> None:
        m.add_process("cpu", 1, "W", worker, priority=1)
        m.job(5_000, ("cpu", 1), b"\x00")

    events, _, jobs = run(build, 20_000)
    deliver = next(e for e in events if isinstance(e, MsgDeliver))
    job = jobs[1]
    assert (job.release_t, job.release_seq) == (5_000, deliver.seq)
    # dispatch, the compute's overhead and time, the ending wait
    assert job.exec_us == job.response_us == 30 + 20 + 1000 + 60


def test_messages_delivered_during_a_job_are_merged_into_it() -> None:
    def build(m: Machine) -> None:
        m.add_process("cpu", 1, "W", worker, priority=1)
        m.job(5_000, ("cpu", 1), b"\x00")
        m.job(5_500, ("cpu", 1), b"\x01")  # while the first is being processed

    _, d, jobs = run(build, 20_000)
    job = jobs[1]
    assert job.merged == 1 and len(jobs) == 2
    # the second message is taken by the first wait: no dispatch, no switch
    assert job.exec_us == 30 + 2 * (20 + 1000 + 60)
    assert job.response_us == job.exec_us
    p = d.processes()[0]
    assert p.merged == 1 and p.busy_max == job.response_us and p.single_max is not None


def test_a_preempted_job_is_not_charged_its_resumption() -> None:
    def build(m: Machine) -> None:
        m.add_process("cpu", 1, "LOW", worker, priority=1, params={"us": 2000})
        m.add_process("cpu", 2, "HIGH", worker, priority=9, params={"us": 500})
        m.job(5_000, ("cpu", 1), b"\x00")
        m.job(5_600, ("cpu", 2), b"\x00")  # preempts LOW in its compute

    _, _, jobs = run(build, 30_000)
    low = next(j for j in jobs if j.pid == 1 and j.release_t == 5_000)
    high = next(j for j in jobs if j.pid == 2 and j.release_t == 5_600)
    assert low.preemptions == 1
    assert low.exec_us == 30 + 20 + 2000 + 60  # the second switch-in is HIGH's cost
    assert low.response_us == low.exec_us + high.exec_us + 30


def test_a_faulted_job_is_not_counted_and_an_open_one_is_kept() -> None:
    def crash(ctx: Context) -> Generator[SVC, Any, None]:
        yield Wait()
        raise RuntimeError("boom")

    def endless(ctx: Context) -> Generator[SVC, Any, None]:
        yield Wait()
        yield Compute(10**9)

    def build(m: Machine) -> None:
        m.add_process("cpu", 1, "CRASH", crash, priority=5)
        m.add_process("cpu", 2, "LONG", endless, priority=1)
        m.job(1_000, ("cpu", 1), b"\x00")
        m.job(1_000, ("cpu", 2), b"\x00")

    _, d, _ = run(build, 50_000)
    by = {p.name: p for p in d.processes()}
    assert by["CRASH"].faulted and by["CRASH"].jobs == 1  # the boot job only
    assert by["LONG"].open_age is not None and by["LONG"].open_age > 40_000


def test_the_observed_period_of_an_alarm_driven_process() -> None:
    def ticking(ctx: Context) -> Generator[SVC, Any, None]:
        while True:
            yield Alarm(10_000 - 80, b"\x00")  # 80 us: its dispatch and the alarm's cost
            yield Compute(100)
            yield Wait()

    _, d, _ = run(lambda m: m.add_process("cpu", 1, "TICK", ticking, priority=1), 100_001)
    p = d.processes()[0]
    assert p.period == (10_000, 10_000, 10_000)
    assert p.dmin.vector()[:3] == [10_000, 20_000, 30_000]


def test_a_process_released_once_has_no_model() -> None:
    def once(ctx: Context) -> Generator[SVC, Any, None]:
        yield Send(("cpu", 2), b"\x00")
        while True:
            yield Wait()

    def build(m: Machine) -> None:
        m.add_process("cpu", 1, "ONCE", once, priority=1)
        m.add_process("cpu", 2, "SINK", worker, priority=2)

    sink = ListSink()
    m = Machine(seed=0, sink=sink)
    m.add_pu("cpu")
    build(m)
    m.run(until_us=10_000)
    report = timing(sink.events)
    once_row = next(p for p in report.processes if p.name == "ONCE")
    assert once_row.verdict == NO_MODEL and "too few" in once_row.why
    sink_row = next(p for p in report.processes if p.name == "SINK")
    assert sink_row.jobs == 2 and sink_row.verdict != NO_MODEL


def test_a_log_cut_short_keeps_its_open_jobs_as_old_as_its_last_event() -> None:
    def endless(ctx: Context) -> Generator[SVC, Any, None]:
        yield Wait()
        yield Compute(10**9)

    def build(m: Machine) -> None:
        m.add_process("cpu", 1, "LONG", endless, priority=1)
        m.add_process("cpu", 2, "TICK", worker, priority=9, params={"us": 100})
        for t in range(10_000, 50_000, 10_000):
            m.job(t, ("cpu", 2), b"\x00")
        m.job(1_000, ("cpu", 1), b"\x00")

    events, _, _ = run(build, 60_000)
    cut = events[:-1]  # no run_end
    report = timing(cut)
    assert not report.complete and report.problem is not None
    long_row = next(p for p in report.processes if p.name == "LONG")
    assert long_row.open_age_us == cut[-1].t - 1_000
