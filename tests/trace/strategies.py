"""Hypothesis strategies for trace events, and a small hand-built run (no kernel)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import msgspec
from hypothesis import strategies as st

from yamabico.trace import events as ev
from yamabico.trace.events import Event
from yamabico.trace.writer import DEFAULT_CHUNK_SIZE, McapWriter

# Text a process or scenario could hold; lone surrogates cannot be encoded as UTF-8.
texts = st.text(st.characters(codec="utf-8"), max_size=12)
ints = st.integers(min_value=-(2**63), max_value=2**63 - 1)
small = st.integers(min_value=-5, max_value=300)
json_values: st.SearchStrategy[Any] = st.recursive(
    st.none() | st.booleans() | ints | st.floats(allow_nan=False, allow_infinity=False) | texts,
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(texts, inner, max_size=3),
    max_leaves=6,
)
addresses = st.lists(st.tuples(texts, small), max_size=3)
states = st.sampled_from([*ev.STATES, "bogus"])

_common = {"seq": st.integers(0, 2**40), "t": st.integers(-(2**40), 2**60), "pu": texts}

_fields: dict[type[Any], dict[str, st.SearchStrategy[Any]]] = {
    ev.Proc: {
        "pid": small,
        "name": texts,
        "priority": small,
        "program": texts,
        "children": addresses,
        "servers": addresses,
    },
    ev.State: {
        "pid": small,
        "from_": st.none() | states,
        "to": states,
        "cause": st.sampled_from(ev.CAUSES),
        "msg": st.none() | ints,
    },
    ev.Svc: {
        "pid": small,
        "svc": texts,
        "args": st.dictionaries(texts, json_values, max_size=3),
        "status": st.sampled_from(ev.STATUSES),
    },
    ev.BufAlloc: {"buf": ints, "size": small, "msg": ints},
    ev.BufFree: {"buf": ints},
    ev.MsgSend: {
        "msg": ints,
        "src_pu": texts,
        "src_pid": small,
        "dst_pu": texts,
        "dst_pid": small,
        "len": small,
        "key": st.none() | small,
        "data": st.binary(max_size=8).map(bytes.hex),
        "buf": ints,
    },
    ev.MsgDeliver: {"msg": ints, "pid": small, "buf": ints},
    ev.MsgReceive: {"msg": ints, "pid": small},
    ev.LinkTx: {"msg": ints, "link": texts, "to_pu": texts},
    ev.LinkRx: {"msg": ints, "link": texts, "from_pu": texts},
    ev.Fault: {"pid": small, "error": texts},
    ev.RunEnd: {"reason": texts, "t_end": ints},
}


def event_of(cls: type[Any]) -> st.SearchStrategy[Event]:
    """Any event of kind ``cls`` (field values need not obey the paper's rules)."""
    return st.builds(cls, **_common, **_fields[cls])


#: Any event of any kind.
any_event: st.SearchStrategy[Event] = st.one_of([event_of(cls) for cls in ev.EVENT_TYPES])


def renumber(events: list[Event]) -> list[Event]:
    """The same events with ``seq`` 0, 1, 2, ... (as the kernel numbers them)."""
    return [msgspec.structs.replace(e, seq=i) for i, e in enumerate(events)]


def ping_pong(rounds: int = 3, *, run_end: bool = True) -> list[Event]:
    """A small plausible run: WALW on ``brain`` sends start to FLW on ``legs`` and back.

    Hand-built from the trace contract (docs/trace-format.md), not by the kernel.
    """
    out: list[Event] = [
        ev.Proc(
            seq=0,
            t=0,
            pu="brain",
            pid=1,
            name="WALW",
            priority=10,
            program="walw",
            children=[("legs", 2)],
        ),
        ev.Proc(seq=0, t=0, pu="legs", pid=2, name="FLW", priority=20, program="flw"),
        ev.State(seq=0, t=0, pu="brain", pid=1, from_=None, to="active", cause="boot"),
        ev.State(seq=0, t=0, pu="legs", pid=2, from_=None, to="active", cause="boot"),
        ev.State(seq=0, t=0, pu="brain", pid=1, from_="active", to="running", cause="dispatch"),
        ev.State(seq=0, t=0, pu="legs", pid=2, from_="active", to="running", cause="dispatch"),
        ev.Svc(seq=0, t=30, pu="legs", pid=2, svc="wait", status="ok"),
        ev.State(seq=0, t=30, pu="legs", pid=2, from_="running", to="wait", cause="wait"),
    ]
    t = 100
    for i in range(rounds):
        m, b = 2 * i, 2 * i
        out += [
            ev.Svc(
                seq=0,
                t=t,
                pu="brain",
                pid=1,
                svc="send",
                args={"dst": ["legs", 2], "len": 1},
                status="ok",
            ),
            ev.BufAlloc(seq=0, t=t, pu="brain", buf=b, size=1, msg=m),
            ev.MsgSend(
                seq=0,
                t=t,
                pu="brain",
                msg=m,
                src_pu="brain",
                src_pid=1,
                dst_pu="legs",
                dst_pid=2,
                len=1,
                key=0,
                data="00",
                buf=b,
            ),
            ev.LinkTx(seq=0, t=t, pu="brain", msg=m, link="brain-legs", to_pu="legs"),
            ev.LinkRx(seq=0, t=t + 500, pu="legs", msg=m, link="brain-legs", from_pu="brain"),
            ev.BufFree(seq=0, t=t + 500, pu="brain", buf=b),
            ev.BufAlloc(seq=0, t=t + 500, pu="legs", buf=b + 1, size=1, msg=m),
            ev.MsgDeliver(seq=0, t=t + 500, pu="legs", msg=m, pid=2, buf=b + 1),
            ev.State(
                seq=0,
                t=t + 500,
                pu="legs",
                pid=2,
                from_="wait",
                to="active",
                cause="message",
                msg=m,
            ),
            ev.State(
                seq=0, t=t + 500, pu="legs", pid=2, from_="active", to="running", cause="dispatch"
            ),
            ev.MsgReceive(seq=0, t=t + 530, pu="legs", msg=m, pid=2),
            ev.Svc(seq=0, t=t + 560, pu="legs", pid=2, svc="wait", status="ok"),
            ev.BufFree(seq=0, t=t + 560, pu="legs", buf=b + 1),
            ev.State(seq=0, t=t + 560, pu="legs", pid=2, from_="running", to="wait", cause="wait"),
        ]
        t += 1000
    if run_end:
        out.append(ev.RunEnd(seq=0, t=t, pu="brain", reason="duration", t_end=t))
    return renumber(out)


def write_log(
    path: Path,
    events: Sequence[Event],
    *,
    seed: int = 0,
    scenario_text: str | None = 'name = "pingpong"\n',
    chunk_size: int = DEFAULT_CHUNK_SIZE,
) -> Path:
    """Record ``events`` to ``path`` with McapWriter and finish the file."""
    writer = McapWriter(
        path,
        scenario_name="pingpong",
        scenario_text=scenario_text,
        seed=seed,
        chunk_size=chunk_size,
    )
    for event in events:
        writer.emit(event)
    writer.close()
    return path
