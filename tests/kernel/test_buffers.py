"""Message buffers: allocated by RCS at send, freed when the receiver next waits."""

from __future__ import annotations

from collections.abc import Generator
from typing import Any

from tests.kernel.helpers import echo, kinds, machine
from yamabico.kernel import SVC, Alarm, Compute, Context, Send, Wait
from yamabico.kernel.pool import BUF_HEADER_BYTES
from yamabico.trace.events import BufAlloc, BufFree, MsgReceive


def client(ctx: Context) -> Generator[SVC, Any, None]:
    yield Send(2, b"\x07abc")
    while True:
        yield Wait()


def test_a_buffer_is_freed_when_the_receiver_next_calls_wait() -> None:
    # "it is freed after the message is processed by the receiver"
    m, sink = machine("brain")
    m.add_process("brain", 1, "CLIENT", client, priority=5)
    m.add_process("brain", 2, "ECHO", echo, priority=1)
    m.run(100_000)
    ev = sink.events
    alloc = [e for e in ev if isinstance(e, BufAlloc)]
    assert [(e.buf, e.size, e.msg) for e in alloc] == [(1, 4, 1), (2, 4, 2)]
    # msg 1 (buf 1) is received by ECHO, which frees it in its next Wait (after its send).
    recv1 = next(i for i, e in enumerate(ev) if isinstance(e, MsgReceive) and e.msg == 1)
    free1 = next(i for i, e in enumerate(ev) if isinstance(e, BufFree) and e.buf == 1)
    assert recv1 < free1
    assert kinds(ev[free1 - 1 : free1 + 1]) == ["svc", "buf_free"]
    assert ev[free1 - 1].svc == "wait" and ev[free1 - 1].pid == 2  # type: ignore[union-attr]
    # ECHO's answer wakes CLIENT (higher priority), which preempts ECHO, takes msg 2 and
    # frees it in its own next Wait; ECHO then resumes and frees msg 1 in its Wait.
    assert [e.buf for e in ev if isinstance(e, BufFree)] == [2, 1]
    assert m.pus["brain"].pool.used == 0


def test_a_buffer_is_held_while_its_message_is_being_processed() -> None:
    def keeps(ctx: Context) -> Generator[SVC, Any, None]:
        yield Wait()
        yield Compute(50_000)  # processing the message: the buffer stays taken
        while True:
            yield Wait()

    m, sink = machine("brain")
    m.add_process("brain", 1, "CLIENT", client, priority=5)
    m.add_process("brain", 2, "KEEPER", keeps, priority=1)
    m.run(20_000)
    assert not [e for e in sink.events if isinstance(e, BufFree)]
    assert m.pus["brain"].pool.used == 4 + BUF_HEADER_BYTES


def test_rcs_messages_wait_for_a_buffer_instead_of_being_lost() -> None:
    def hog(ctx: Context) -> Generator[SVC, Any, None]:
        yield Alarm(1_000, b"\x01")  # fires while the pool is full
        yield Send(2, bytes(50))  # fills the pool
        msg = yield Wait()  # the alarm cannot be delivered until SINK frees its buffer
        ctx.params["got"].append((m.now_us, msg.sender, msg.data))
        while True:
            yield Wait()

    def sink_proc(ctx: Context) -> Generator[SVC, Any, None]:
        yield Wait()  # takes msg 1 (50 bytes) ...
        yield Compute(5_000)  # ... processes it past the alarm's time ...
        while True:
            yield Wait()  # ... and frees its buffer only here

    got: list[Any] = []
    m, _ = machine("brain", pool_bytes=56)  # 50 + 4 taken: no room for 1 + 4 more
    m.add_process("brain", 1, "HOG", hog, priority=5, params={"got": got})
    m.add_process("brain", 2, "SINK", sink_proc, priority=1)
    m.run(100_000)
    assert len(got) == 1
    t_us, sender, data = got[0]
    assert sender == ("brain", 0) and data == b"\x01"
    assert t_us > 5_000  # delivered only after a buffer came free, not lost
