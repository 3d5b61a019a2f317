"""Alarms, job commands and the fixed process set."""

from __future__ import annotations

from collections.abc import Generator
from typing import Any

import pytest

from tests.kernel.helpers import idle, machine
from yamabico.errors import MachineError
from yamabico.kernel import SVC, Alarm, Context, Wait
from yamabico.trace.events import MsgSend, State


def cyclic(ctx: Context) -> Generator[SVC, Any, None]:
    while True:
        yield Alarm(10_000, b"\x09")  # the cycle time comes from RCS, not from a self-wake
        msg = yield Wait()
        ctx.params["seen"].append((msg.sender, msg.data, msg.from_rcs))


def test_an_alarm_is_a_message_from_rcs_after_the_given_time() -> None:
    seen: list[Any] = []
    m, sink = machine("brain")
    m.add_process("brain", 1, "CYCLE", cyclic, priority=1, params={"seen": seen})
    m.run(35_000)
    sends = [e for e in sink.events if isinstance(e, MsgSend)]
    assert [(e.src_pu, e.src_pid, e.dst_pid, e.key) for e in sends] == [("brain", 0, 1, 9)] * 3
    alarm_svc = [e.t for e in sink.events if type(e).__name__ == "Svc" and e.svc == "alarm"]  # type: ignore[union-attr]
    assert [s.t - a for s, a in zip(sends, alarm_svc, strict=False)] == [10_000] * 3
    assert seen == [(("brain", 0), b"\x09", True)] * 3
    # Every wake-up is caused by an RCS message, never by the process itself.
    wakes = [e for e in sink.events if isinstance(e, State) and e.cause == "message"]
    assert [w.msg for w in wakes] == [s.msg for s in sends]


def test_a_job_command_wakes_a_process_at_its_time() -> None:
    m, sink = machine("brain")
    m.add_process("brain", 4, "TASK", idle, priority=1)
    m.job(2_500, ("brain", 4), b"\x00")  # "wake up": <0> start from RCS
    m.run(10_000)
    (send,) = [e for e in sink.events if isinstance(e, MsgSend)]
    assert (send.t, send.src_pid, send.dst_pid, send.data) == (2_500, 0, 4, "00")


def test_the_process_set_is_fixed_at_boot() -> None:
    m, _ = machine("brain")
    m.add_process("brain", 1, "A", idle, priority=1)
    m.run(1_000)
    with pytest.raises(MachineError, match="after boot"):
        m.add_process("brain", 2, "B", idle, priority=1)


@pytest.mark.parametrize(
    ("pid", "priority", "match"),
    [(0, 1, "1..255"), (256, 1, "1..255"), (1, 256, "priority"), (1, -1, "priority")],
)
def test_pids_are_one_byte_and_priorities_0_to_255(pid: int, priority: int, match: str) -> None:
    m, _ = machine("brain")
    with pytest.raises(MachineError, match=match):
        m.add_process("brain", pid, "P", idle, priority=priority)


def test_a_declared_child_must_exist() -> None:
    m, _ = machine("brain")
    m.add_process("brain", 1, "PARENT", idle, priority=1, children=[("brain", 9)])
    with pytest.raises(MachineError, match="no process 9"):
        m.run(1_000)


def test_a_device_message_over_255_bytes_is_refused_not_cut() -> None:
    m, _ = machine("brain")
    m.add_process("brain", 1, "A", idle, priority=1)
    m.post(("brain", 1), bytes(255))  # the longest a message can be
    with pytest.raises(MachineError, match="256 bytes; at most 255"):
        m.post(("brain", 1), bytes(256))
