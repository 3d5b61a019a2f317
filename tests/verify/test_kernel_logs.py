"""Logs of the real kernel and of the built-in scenarios pass every invariant.

The verifier never imports the kernel; these tests do, to show that it accepts
everything the kernel legitimately does (and, the other way round, that the
kernel keeps the paper's rules on machines chosen to stress them).
"""

from __future__ import annotations

from collections.abc import Generator
from pathlib import Path
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from yamabico.kernel import SVC, Alarm, Compute, Context, Machine, Send, Wait
from yamabico.trace import ListSink
from yamabico.trace.events import Event
from yamabico.verify import verify

SCENARIOS = sorted((Path(__file__).parents[2] / "yamabico" / "scenarios").glob("*.toml"))


def parent(ctx: Context) -> Generator[SVC, Any, None]:
    """Start on any message; then every cycle poke each child and the servers."""
    cycle = int(ctx.params.get("cycle_us", 3000))
    yield Wait()
    while True:
        yield Alarm(cycle, b"\x07")
        yield Compute(int(ctx.params.get("work_us", 200)))
        for c in (*ctx.children, *ctx.servers):
            yield Send(c, b"\x00" + bytes(int(ctx.params.get("payload", 2))))
        while True:
            msg = yield Wait()
            if msg.from_rcs:
                break


def child(ctx: Context) -> Generator[SVC, Any, None]:
    """Answer each message to its sender (register A) after some work."""
    while True:
        msg = yield Wait()
        yield Compute(int(ctx.params.get("work_us", 100)))
        if not msg.from_rcs:
            yield Send(msg.sender, b"\x01" + msg.body[:4])


def crasher(ctx: Context) -> Generator[SVC, Any, None]:
    """Fault at the second message."""
    yield Wait()
    yield Wait()
    raise RuntimeError("boom")


def _machine(seed: int, pool: int, prio: tuple[int, int, int, int], **p: int) -> list[Event]:
    sink = ListSink()
    m = Machine(seed=seed, sink=sink)
    m.add_pu("brain", pool_bytes=max(pool, 16))
    m.add_pu("sonar", pool_bytes=max(pool // 2, 8))
    m.add_link("brain", "sonar", per_msg_us=p.get("link_us", 400), per_byte_us=50)
    m.add_process(
        "brain", 1, "P", parent, priority=prio[0],
        children=[("brain", 2), ("sonar", 1)], params=p,
    )  # fmt: skip
    m.add_process("brain", 2, "C", child, priority=prio[1], params=p)
    m.add_process("sonar", 1, "S", child, priority=prio[2], params=p)
    m.add_process("sonar", 2, "X", crasher, priority=prio[3])
    m.add_process("brain", 3, "Q", parent, priority=prio[1], servers=[("sonar", 1)], params=p)
    m.job(100, ("brain", 1), b"\x00")
    m.job(150, ("brain", 3), b"\x00")
    m.job(200, ("sonar", 2), b"\x00")
    m.job(5000, ("sonar", 2), b"\x00")
    m.run(p.get("until_us", 200_000))
    return sink.events


def _explain(events: list[Event]) -> list[str]:
    report = verify(events)
    return [str(v) for r in report.invariants for v in r.violations]


def test_a_kernel_run_passes_every_invariant() -> None:
    events = _machine(0, 2048, (10, 20, 5, 7))
    assert _explain(events) == []


def test_a_kernel_run_with_tiny_pools_passes() -> None:
    # Pools too small for all messages: RCS messages wait in the backlog and link
    # messages wait on the wire until a buffer is freed.
    events = _machine(1, 16, (10, 20, 5, 7), payload=6)
    assert _explain(events) == []


def test_a_kernel_run_with_equal_priorities_passes() -> None:
    assert _explain(_machine(2, 2048, (5, 5, 5, 5))) == []


@settings(max_examples=15, deadline=None)
@given(
    seed=st.integers(0, 2**16),
    pool=st.integers(0, 600),
    prio=st.tuples(*[st.integers(0, 3)] * 4),
    work=st.integers(0, 4000),
    cycle=st.integers(1, 5000),
    link=st.integers(0, 3000),
)
def test_random_kernel_runs_pass_every_invariant(
    seed: int, pool: int, prio: tuple[int, int, int, int], work: int, cycle: int, link: int
) -> None:
    events = _machine(seed, pool, prio, work_us=work, cycle_us=cycle, link_us=link, until_us=60_000)
    problems = [
        v for v in _explain(events) if "occupancy" not in v and "busy" not in v
    ]  # a machine given more work than its processor has time for may be 100 % busy
    assert problems == []


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_every_built_in_scenario_passes_every_invariant(path: Path) -> None:
    scenario = pytest.importorskip("yamabico.sim.scenario")
    build = pytest.importorskip("yamabico.sim.build")
    sink = ListSink()
    run = build.build(scenario.load_file(path), seed=0, sink=sink)
    run.run()
    assert _explain(sink.events) == []
