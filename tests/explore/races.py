"""Machines with planted races, for the explorer's tests (default schedule passes)."""

from __future__ import annotations

from collections.abc import Generator
from typing import Any

from yamabico.explore.run import Target
from yamabico.kernel import SVC, Alarm, Chooser, Context, Machine, Message, Send, Wait
from yamabico.trace.sink import ListSink

Gen = Generator[SVC, Any, None]


def _sender(ctx: Context) -> Gen:
    yield Send(ctx.servers[0], bytes([ctx.params["key"]]))
    while True:
        yield Wait()


def _ordered_receiver(ctx: Context) -> Gen:
    first: Message = yield Wait()
    second: Message = yield Wait()
    # the planted assumption: A's message always comes first
    assert (first.data[0], second.data[0]) == (1, 2), "B's message came before A's"
    while True:
        yield Wait()


def two_senders(per_msg_max_us: int = 0) -> Target:
    """A on PU a and B on PU b each send once to R on PU c; R assumes A's comes first."""

    def build(sink: ListSink, chooser: Chooser) -> tuple[Machine, int, int | None]:
        m = Machine(sink=sink)
        m.chooser = chooser
        for pu in ("a", "b", "c"):
            m.add_pu(pu)
        m.add_link("a", "c", per_msg_us=500)
        m.add_link("b", "c", per_msg_us=500)
        if per_msg_max_us:
            for _, ab, ba in m.links:
                ab.per_msg_max_us = ba.per_msg_max_us = per_msg_max_us
        m.add_process("c", 1, "R", _ordered_receiver, priority=5)
        m.add_process("a", 1, "A", _sender, priority=5, servers=[("c", 1)], params={"key": 1})
        m.add_process("b", 1, "B", _sender, priority=5, servers=[("c", 1)], params={"key": 2})
        return m, 100_000, None

    return Target("two-senders", build)


def _parent(ctx: Context) -> Gen:
    child = ctx.children[0]
    yield Send(child, b"\x01")
    yield Alarm(ctx.params["alarm_us"], b"\x09")
    answer: Message = yield Wait()
    # the planted assumption: the child's answer comes before the alarm
    assert answer.data[0] == 2, "the alarm came before the child's answer"
    while True:
        yield Wait()


def _child(ctx: Context) -> Gen:
    while True:
        msg: Message = yield Wait()
        yield Send(msg.sender, b"\x02")


def answer_before_alarm() -> Target:
    """A parent on PU a asks a child on PU b; it assumes the answer precedes its alarm.

    With the link's nominal latency the answer lands just before the alarm; the
    declared range [500, 700] us lets it come later.
    """

    def build(sink: ListSink, chooser: Chooser) -> tuple[Machine, int, int | None]:
        m = Machine(sink=sink)
        m.chooser = chooser
        m.add_pu("a")
        m.add_pu("b")
        m.add_link("a", "b", per_msg_us=500, per_byte_us=0)
        for _, ab, ba in m.links:
            ab.per_msg_max_us = ba.per_msg_max_us = 700
        m.add_process("b", 1, "CHILD", _child, priority=5)
        m.add_process(
            "a", 1, "PARENT", _parent, priority=5, children=[("b", 1)], params={"alarm_us": 1150}
        )
        return m, 100_000, None

    return Target("answer-before-alarm", build)
