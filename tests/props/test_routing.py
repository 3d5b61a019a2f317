"""The checker's routing changes no verdict and no witness.

:class:`~yamabico.props.PropsChecker` shows an event only to the monitors it can
concern now (a value index, the monitors' live roles, a message's head fields
memoized, the fields a property reads only). Here every monitor is shown every event
of its topics, with every field, and the clock is advanced for every monitor at every
event; on random message traces with random properties the reports are the same.
A deadline missed at an event no property reads is reported there, in ``feed`` and
``tee`` alike.
"""

from __future__ import annotations

from collections.abc import Iterator

from hypothesis import given, settings
from hypothesis import strategies as st

from tests.props.traces import A, B, trace
from yamabico.props import PropsChecker, Witness, parse
from yamabico.props import language as L
from yamabico.props.monitors import Monitor
from yamabico.props.report import Point, PropertyResult
from yamabico.props.topics import Context
from yamabico.trace.events import Event, MsgReceive, MsgSend, Proc, RunEnd, State

NAMES = ("WALW", "FLW", "CD", "MF")


def _pid(ev: Event) -> int | None:
    return getattr(ev, "pid", getattr(ev, "src_pid", None))


def everything(props: list[L.Property], events: list[Event]) -> list[PropertyResult]:
    """Every monitor shown every event of its topics, with all the fields."""
    monitors = [Monitor(p) for p in props]
    ctx = Context(join=True, pose_derived=True)
    seen: set[str] = set()
    t_end: int | None = None
    last_t = 0
    for i, ev in enumerate(events):
        kind: str = ev.__struct_config__.tag  # type: ignore[assignment]
        if isinstance(ev, Proc):
            ctx.note_proc(ev)
        if isinstance(ev, RunEnd):
            t_end = ev.t_end
        pt = Point(ev.seq, ev.t, ev.pu, _pid(ev))
        for m in monitors:
            if i == 0:
                m.start(pt)
            m.expire(ev.t)
        rec = ctx.kernel(ev)
        seen.add(kind)
        for m in monitors:
            if kind in m.topics:
                m.on(kind, rec, pt)
        last_t = ev.t
    end = t_end if t_end is not None else last_t
    return [m.finish(end, t_end is not None, frozenset(seen)) for m in monitors]


@st.composite
def message_traces(draw: st.DrawFn) -> list[Event]:
    out: list[Event] = [
        Proc(seq=i, t=0, pu="brain", pid=i + 1, name=n, priority=1, program="x")
        for i, n in enumerate(NAMES)
    ]
    t = 0
    in_flight: list[int] = []
    for msg in range(draw(st.integers(0, 30))):
        t += draw(st.sampled_from([0, 1000, 4000, 5000, 9000, 20000]))
        seq = len(out)
        if len(in_flight) > 0 and draw(st.booleans()):
            m = in_flight.pop(draw(st.integers(0, len(in_flight) - 1)))
            out.append(MsgReceive(seq=seq, t=t, pu="brain", msg=m, pid=1 + m % len(NAMES)))
            continue
        if draw(st.integers(0, 4)) == 0:  # an event no property reads
            out.append(State(seq=seq, t=t, pu="brain", pid=1, from_="run", to="wait", cause="svc"))
            continue
        src, dst = draw(st.integers(1, 4)), 1 + msg % len(NAMES)
        out.append(
            MsgSend(
                seq=seq,
                t=t,
                pu="brain",
                msg=msg,
                src_pu="brain",
                src_pid=src,
                dst_pu="brain",
                dst_pid=dst,
                len=2,
                key=draw(st.integers(0, 2)),
                data="0000",
                buf=0,
            )
        )
        in_flight.append(msg)
    t += draw(st.sampled_from([0, 1, 10000]))
    out.append(RunEnd(seq=len(out), t=t, pu="brain", reason="duration", t_end=t))
    return out


def _event(draw: st.DrawFn, alias: str | None = None, ref: str | None = None) -> str:
    topic = draw(st.sampled_from(["msg_send", "msg_receive"]))
    parts = []
    if draw(st.booleans()):
        parts.append(f'src_name = "{draw(st.sampled_from(NAMES))}"')
    if draw(st.booleans()):
        parts.append(f'dst_name = "{draw(st.sampled_from(NAMES))}"')
    if draw(st.booleans()):
        parts.append(f"key = {draw(st.integers(0, 2))}")
    if ref is not None and draw(st.booleans()):
        parts.append(f"src = @{ref}.dst")
    pred = f" {{{' and '.join(parts)}}}" if parts else ""
    return f"{topic}{f' as {alias}' if alias else ''}{pred}"


@st.composite
def properties(draw: st.DrawFn) -> str:
    scope = draw(st.sampled_from(["globally", "after", "until", "after-until"]))
    head = {
        "globally": "globally",
        "after": f"after {_event(draw)}",
        "until": f"until {_event(draw)}",
        "after-until": f"after {_event(draw)} until {_event(draw)}",
    }[scope]
    within = draw(st.sampled_from(["", " within 5 ms", " within 10 ms"]))
    kind = draw(st.sampled_from(["no", "some", "most", "causes", "requires", "forbids"]))
    if kind in ("no", "some"):
        body = f"{kind} {_event(draw)}{within}"
    elif kind == "most":
        body = f"at most 1 {_event(draw)} within 10 ms"
    elif kind == "requires":
        body = f"{_event(draw, 'R')} requires {_event(draw, ref='R')}{within}"
    else:
        body = f"{_event(draw, 'R')} {kind} {_event(draw, ref='R')}{within}"
    return f"{head}: {body}"


@settings(max_examples=150, deadline=None)
@given(events=message_traces(), texts=st.lists(properties(), min_size=1, max_size=4))
def test_routing_changes_no_verdict_and_no_witness(events: list[Event], texts: list[str]) -> None:
    props = parse("\n".join(f"# id: p{i}\n{text}\n" for i, text in enumerate(texts)))
    got = PropsChecker(props).report_after(events).results
    want = everything(props, events)
    assert [r.to_dict() for r in got] == [r.to_dict() for r in want]


def _states(times_ms: list[float]) -> list[Event]:
    """``state`` events (no property here reads them) at ``times_ms``."""
    return [
        State(
            seq=100 + i, t=round(ms * 1000), pu="brain", pid=1, from_="run", to="wait", cause="svc"
        )
        for i, ms in enumerate(times_ms)
    ]


def _consumed(
    records: list[Event], found: list[Witness], taken: list[Event] | None = None
) -> Iterator[Event]:
    """``records`` until a violation is found (those given so far in ``taken``)."""
    for r in records:
        if found:
            return
        if taken is not None:
            taken.append(r)
        yield r


def test_a_deadline_missed_at_an_event_no_property_reads_is_reported_there() -> None:
    # a@0 asks for b within 10 ms; state events at 5, 10, 12 and 40 ms: the miss is known
    # at the one of 12 ms, in feed (verify's and the fuzzer's way) and in tee (the audit's).
    records = [*trace("a@0", complete=False), *_states([5, 10, 12, 40])]
    prop = parse(f"globally: {A} causes {B} within 10 ms")
    for way in ("feed", "tee"):
        found: list[Witness] = []
        taken: list[Event] = []
        checker = PropsChecker(prop, found.append)
        if way == "feed":
            checker.feed(_consumed(records, found, taken))
        else:
            for _ in checker.tee(_consumed(records, found, taken)):
                pass
        assert taken[-1].t == 12_000, way
        (w,) = found
        assert (w.t, w.at_t, w.deadline) == (0, 10_000, 10_000)


def test_an_existence_deadline_is_reported_when_the_clock_passes_it_and_at_run_end() -> None:
    prop = parse(f"globally: some {A} within 10 ms")
    found: list[Witness] = []
    checker = PropsChecker(prop, found.append)
    records = [*trace("b@0", complete=False), *_states([10, 11, 40])]
    checker.feed(_consumed(records, found))
    (w,) = found
    assert (w.t, w.at_t, w.deadline) == (0, 10_000, 10_000)
    assert checker._last_t == 11_000  # stopped at the state of 11 ms
    ended = PropsChecker(prop).report_after(trace("b@0", end_ms=30))
    (w,) = ended.results[0].violations
    assert (w.t, w.at_t, w.deadline) == (0, 10_000, 10_000)
