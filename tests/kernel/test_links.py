"""Links between PUs: FIFO serial lines with latency; nothing is lost."""

from __future__ import annotations

from collections.abc import Generator
from typing import Any

from tests.kernel.helpers import echo, idle, kinds, machine
from yamabico.kernel import SVC, Context, CostModel, Send, Wait
from yamabico.trace.events import LinkRx, LinkTx, MsgDeliver, MsgReceive, Svc


def burst(ctx: Context) -> Generator[SVC, Any, None]:
    for i in range(3):
        yield Send(("sonar", 1), bytes([i]) + bytes(9))
    while True:
        yield Wait()


def test_a_remote_message_crosses_the_link_and_lands_in_a_destination_buffer() -> None:
    m, sink = machine("brain", "sonar")
    m.add_link("brain", "sonar", per_msg_us=500, per_byte_us=100)
    m.add_process("brain", 1, "PARENT", burst, priority=1)
    m.add_process("sonar", 1, "CHILD", idle, priority=1)
    m.run(100_000)
    first = [e for e in sink.events if getattr(e, "msg", None) == 1 and type(e).__name__ != "State"]
    assert [(type(e).__name__, e.pu) for e in first] == [
        ("BufAlloc", "brain"),
        ("MsgSend", "brain"),
        ("LinkTx", "brain"),
        ("BufAlloc", "sonar"),
        ("LinkRx", "sonar"),
        ("MsgDeliver", "sonar"),
        ("MsgReceive", "sonar"),
    ]
    tx = [e for e in sink.events if isinstance(e, LinkTx)]
    rx = [e for e in sink.events if isinstance(e, LinkRx)]
    # One message on the wire at a time: each next one starts when the last arrived.
    latency = 500 + 100 * 10
    assert [r.t - x.t for x, r in zip(tx, rx, strict=True)] == [latency] * 3
    assert [x.t for x in tx[1:]] == [r.t for r in rx[:2]]
    assert [e.msg for e in sink.events if isinstance(e, MsgReceive)] == [1, 2, 3]  # FIFO


def test_a_full_destination_pool_holds_the_message_in_the_link() -> None:
    def slow(ctx: Context) -> Generator[SVC, Any, None]:
        first = yield Wait()
        del first
        while True:
            yield Wait()

    m, sink = machine("brain", "sonar", pool_bytes=20)  # one 10-byte message per PU
    m.add_link("brain", "sonar", per_msg_us=100, per_byte_us=0)
    m.add_process("brain", 1, "PARENT", burst, priority=1)
    m.add_process("sonar", 1, "CHILD", slow, priority=1)
    m.run(100_000)
    delivered = [e.msg for e in sink.events if isinstance(e, MsgDeliver)]
    sends = [e for e in sink.events if isinstance(e, Svc) and e.svc == "send"]
    # The source pool holds one message at a time, so later sends get ENOBUF while the
    # first is held; but no message that was accepted is ever lost.
    accepted = sum(1 for e in sends if e.status == "ok")
    assert accepted >= 2 and len(delivered) == accepted


def test_remote_ping_pong_gets_its_answer_from_register_a() -> None:
    def ping(ctx: Context) -> Generator[SVC, Any, None]:
        yield Send(ctx.servers[0], b"\x02hi")
        msg = yield Wait()
        ctx.params["answer"].append((msg.sender, msg.data))
        while True:
            yield Wait()

    answer: list[Any] = []
    m, sink = machine("brain", "leg", costs=CostModel())
    m.add_link("brain", "leg")
    m.add_process(
        "brain", 3, "PING", ping, priority=1, servers=[("leg", 1)], params={"answer": answer}
    )
    m.add_process("leg", 1, "ECHO", echo, priority=1)
    m.run(100_000)
    assert answer == [(("leg", 1), b"\x02hi")]
    assert kinds(sink.events).count("link_tx") == 2
