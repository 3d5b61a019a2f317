"""The chooser seam: the default keeps every event, another chooser changes the order."""

from __future__ import annotations

from collections.abc import Generator
from typing import Any

from yamabico.kernel import SVC, Choice, Context, DefaultChooser, Machine, Send, Wait
from yamabico.kernel.choice import ORDER, choose, span_values, wire_us
from yamabico.sim.build import build
from yamabico.sim.builtins import load
from yamabico.trace.events import Event, MsgReceive, MsgSend
from yamabico.trace.sink import ListSink

Gen = Generator[SVC, Any, None]


def _events(name: str, chooser: object | None, until_us: int = 10_000_000) -> list[Event]:
    sink = ListSink()
    run = build(load(name), 0, sink=sink)
    run.machine.chooser = chooser  # type: ignore[assignment]
    run.machine.run(until_us)
    return sink.events


def test_default_chooser_keeps_every_event() -> None:
    for name in ("relay", "maze"):
        assert _events(name, DefaultChooser()) == _events(name, None)


class _BFirst:
    """Runs PU b first at every tie it is in: a schedule the default never runs."""

    def __init__(self) -> None:
        self.seen: list[Choice] = []

    def choose(self, choice: Choice) -> int:
        self.seen.append(choice)
        return choice.options.index("b") if "b" in choice.options else 0


def _two_senders(chooser: object | None) -> list[Event]:
    """A on PU a and B on PU b each send at boot to R on PU c: a tie between a and b."""

    def sender(ctx: Context) -> Gen:
        yield Send(("c", 1), bytes([ctx.pid]))
        while True:
            yield Wait()

    def receiver(ctx: Context) -> Gen:
        while True:
            yield Wait()

    sink = ListSink()
    m = Machine(sink=sink)
    for pu in "abc":
        m.add_pu(pu)
    m.add_link("a", "c")
    m.add_link("b", "c")
    m.add_process("c", 1, "R", receiver, priority=1)
    m.add_process("a", 1, "A", sender, priority=1)
    m.add_process("b", 2, "B", sender, priority=1)
    m.chooser = chooser  # type: ignore[assignment]
    m.run(100_000)
    return sink.events


def test_another_chooser_is_asked_and_changes_the_order() -> None:
    last = _BFirst()
    changed = _two_senders(last)
    assert any(c.kind == ORDER and c.options[0] == "a" and "b" in c.options for c in last.seen)
    assert _two_senders(DefaultChooser()) == _two_senders(None)
    heard = [e.msg for e in _two_senders(None) if type(e) is MsgReceive]
    senders = {e.msg: e.src_pid for e in _two_senders(None) if type(e) is MsgSend}
    assert [senders[m] for m in heard] == [1, 2]  # the default: A's first
    senders = {e.msg: e.src_pid for e in changed if type(e) is MsgSend}
    assert [senders[e.msg] for e in changed if type(e) is MsgReceive] == [2, 1]


def test_ranges_and_the_default_option() -> None:
    assert span_values(400, 600) == (400, 600, 500)
    assert span_values(400, 401) == (400, 401)
    assert span_values(5, 5) == (5,)
    m = Machine()
    m.add_pu("a")
    m.add_pu("b")
    m.add_link("a", "b", per_msg_us=400, per_byte_us=0)
    _, ab, _ = m.links[0]
    ab.per_msg_max_us = 600
    assert wire_us(m, ab, 3) == 400  # no chooser: the nominal latency
    m.chooser = DefaultChooser()
    assert wire_us(m, ab, 3) == 400
    assert choose(m, Choice("fault", "f", ("none", "fault"), prob=1.0)) == 0

    class Hi:
        def choose(self, choice: Choice) -> int:
            return 1

    m.chooser = Hi()
    assert wire_us(m, ab, 3) == 600
    ab.stall_us = 10_000
    assert wire_us(m, ab, 3) == 10_600
