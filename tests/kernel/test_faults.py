"""A crash of a process is a `fault` event; the kernel keeps going."""

from __future__ import annotations

from collections.abc import Generator
from typing import Any

import pytest

from tests.kernel.helpers import machine, statuses
from yamabico.kernel import SVC, Compute, Context, Send, Wait
from yamabico.trace.events import BufFree, Fault, MsgDeliver


def crashes(ctx: Context) -> Generator[SVC, Any, None]:
    msg = yield Wait()
    yield Compute(10)
    raise RuntimeError(f"bad key {msg.key}")


def yields_junk(ctx: Context) -> Generator[SVC, Any, None]:
    yield Wait()
    yield "not an svc"  # type: ignore[misc]


def returns(ctx: Context) -> Generator[SVC, Any, None]:
    yield Wait()


def steady(ctx: Context) -> Generator[SVC, Any, None]:
    for _ in range(3):
        yield Send(1, b"\x05")
        yield Compute(1_000)
    while True:
        yield Wait()


@pytest.mark.parametrize(
    ("program", "error"),
    [
        (crashes, "RuntimeError: bad key 5"),
        (yields_junk, "yielded 'not an svc' (str), which is not an SVC"),
        (returns, "program returned: an RCS process never ends, it waits"),
    ],
)
def test_a_faulty_process_is_recorded_and_the_others_keep_running(program: Any, error: str) -> None:
    m, sink = machine("brain")
    m.add_process("brain", 1, "FAULTY", program, priority=9)
    m.add_process("brain", 2, "STEADY", steady, priority=1)
    m.run(100_000)
    faults = [(e.pid, e.error) for e in sink.events if isinstance(e, Fault)]
    assert faults == [(1, error)]
    # STEADY sent all three messages; the ones after the fault are still delivered (queued).
    assert statuses(sink.events, "send") == [(2, "send", "ok")] * 3
    assert len([e for e in sink.events if isinstance(e, MsgDeliver)]) == 3
    # The faulty process never runs again, and RCS reclaimed the buffer it was processing.
    fault_seq = next(e.seq for e in sink.events if isinstance(e, Fault))
    assert not [
        e
        for e in sink.events
        if e.seq > fault_seq
        and getattr(e, "pid", None) == 1
        and e.pu == "brain"
        and type(e).__name__ == "State"
    ]
    assert [e.buf for e in sink.events if isinstance(e, BufFree)] == [1]
