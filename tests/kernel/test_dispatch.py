"""The dispatcher: priorities at boot, preemption, and no time slicing."""

from __future__ import annotations

from collections.abc import Generator
from typing import Any

from tests.kernel.helpers import dispatches, idle, machine, states
from yamabico.kernel import SVC, Compute, Context, CostModel, Send, Wait

FREE = CostModel(switch_us=0)


def worker(ctx: Context) -> Generator[SVC, Any, None]:
    yield Compute(ctx.params.get("us", 1000))
    while True:
        msg = yield Wait()
        yield Compute(ctx.params.get("us", 1000))
        del msg


def test_boot_dispatches_in_priority_order_and_each_runs_until_it_waits() -> None:
    m, sink = machine("brain", costs=FREE)
    m.add_process("brain", 1, "LOW", worker, priority=5)
    m.add_process("brain", 2, "HIGH", worker, priority=20)
    m.add_process("brain", 3, "MID", worker, priority=10)
    m.run(100_000)
    # "At power-on every process is active": three boots, then strict priority order,
    # each one running (never interleaved) until its own wait.
    assert states(sink.events)[:3] == [
        (0, 1, "active", "boot"),
        (0, 2, "active", "boot"),
        (0, 3, "active", "boot"),
    ]
    run = [(pid, to) for _, pid, to, _ in states(sink.events)[3:]]
    assert run == [
        (2, "running"), (2, "wait"),
        (3, "running"), (3, "wait"),
        (1, "running"), (1, "wait"),
    ]  # fmt: skip


def test_equal_priorities_run_in_the_order_they_became_active() -> None:
    m, sink = machine("brain", costs=FREE)
    for pid in (4, 2, 9):
        m.add_process("brain", pid, f"P{pid}", worker, priority=7)
    m.run(100_000)
    assert dispatches(sink.events, "brain") == [4, 2, 9]


def test_a_higher_priority_message_preempts_and_the_preempted_compute_resumes() -> None:
    m, sink = machine("brain", costs=FREE)
    m.add_process("brain", 1, "LOW", worker, priority=1, params={"us": 10_000})
    m.add_process("brain", 2, "HIGH", worker, priority=9, params={"us": 500})
    m.job(3_000, ("brain", 2), b"\x00")
    m.run(100_000)
    c = FREE.compute_us
    w = FREE.wait_us
    # HIGH runs first (boot), waits at c+500+w; LOW then computes 10 000 us; the job's
    # message at t=3000 preempts it at once; LOW resumes with exactly what it still owed.
    high_waits = c + 500 + w
    assert states(sink.events)[2:] == [
        (0, 2, "running", "dispatch"),
        (high_waits, 2, "wait", "wait"),
        (high_waits, 1, "running", "dispatch"),
        (3_000, 2, "active", "message"),
        (3_000, 1, "active", "preempt"),
        (3_000, 2, "running", "dispatch"),
        (3_000 + c + 500 + w, 2, "wait", "wait"),
        (3_000 + c + 500 + w, 1, "running", "dispatch"),
        # LOW's compute ends after its full 10 000 us of running time: it is delayed by
        # exactly HIGH's running time, then LOW waits.
        (high_waits + (c + 10_000) + (c + 500 + w) + w, 1, "wait", "wait"),
    ]


def started_worker(ctx: Context) -> Generator[SVC, Any, None]:
    yield Wait()
    yield Compute(10_000)
    while True:
        yield Wait()


def test_an_equal_or_lower_priority_message_never_preempts() -> None:
    m, sink = machine("brain", costs=FREE)
    m.add_process("brain", 1, "RUNNER", started_worker, priority=5)
    m.add_process("brain", 2, "EQUAL", idle, priority=5)
    m.add_process("brain", 3, "LOWER", idle, priority=1)
    m.job(500, ("brain", 1), b"\x00")
    m.job(1_000, ("brain", 2), b"\x00")
    m.job(1_000, ("brain", 3), b"\x00")
    m.run(100_000)
    after = [(t, pid, to, cause) for t, pid, to, cause in states(sink.events) if t >= 1_000]
    runner_waits = 500 + FREE.compute_us + 10_000 + FREE.wait_us
    assert after == [
        (1_000, 2, "active", "message"),
        (1_000, 3, "active", "message"),
        (runner_waits, 1, "wait", "wait"),
        (runner_waits, 2, "running", "dispatch"),
        (runner_waits + FREE.wait_us, 2, "wait", "wait"),
        (runner_waits + FREE.wait_us, 3, "running", "dispatch"),
        (runner_waits + 2 * FREE.wait_us, 3, "wait", "wait"),
    ]


def sender(ctx: Context) -> Generator[SVC, Any, None]:
    yield Send(ctx.children[0], b"\x00")
    yield Compute(100)
    while True:
        yield Wait()


def test_sending_to_a_higher_priority_process_preempts_the_sender_at_once() -> None:
    m, sink = machine("brain", costs=FREE)
    m.add_process("brain", 1, "PARENT", sender, priority=1, children=[("brain", 2)])
    m.add_process("brain", 2, "CHILD", idle, priority=9)
    m.run(100_000)
    send_t = FREE.wait_us + FREE.send_us + FREE.send_per_byte_us
    assert states(sink.events)[2:7] == [
        (0, 2, "running", "dispatch"),
        (FREE.wait_us, 2, "wait", "wait"),
        (FREE.wait_us, 1, "running", "dispatch"),
        (send_t, 2, "active", "message"),
        (send_t, 1, "active", "preempt"),
    ]


def test_a_context_switch_costs_running_time_of_the_process_switched_in() -> None:
    costs = CostModel(switch_us=30)
    m, sink = machine("brain", costs=costs)
    m.add_process("brain", 1, "ONLY", idle, priority=1)
    m.run(10_000)
    # Dispatch at 0 takes no virtual time; the process pays 30 us, then its wait.
    assert states(sink.events) == [
        (0, 1, "active", "boot"),
        (0, 1, "running", "dispatch"),
        (30 + costs.wait_us, 1, "wait", "wait"),
    ]
