"""Property tests: random valid traces pass every invariant; each mutation is caught."""

from __future__ import annotations

from collections.abc import Callable

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.verify.builder import TraceBuilder, delete, insert, kind, replace
from yamabico.trace.events import STATES, Event
from yamabico.verify import verify

SETTINGS = settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@st.composite
def valid_traces(draw: st.DrawFn) -> list[Event]:
    """A random machine of two linked PUs, driven by random valid operations."""
    b = TraceBuilder()
    n = {"A": draw(st.integers(1, 3)), "B": draw(st.integers(1, 3))}
    addresses = [(pu, pid) for pu in ("A", "B") for pid in range(1, n[pu] + 1)]
    root = addresses[0]
    for pu, pid in addresses:
        prio = draw(st.integers(0, 9))
        if (pu, pid) == root:
            b.proc(pu, pid, "P", prio, children=[a for a in addresses if a != root])
        else:
            b.proc(pu, pid, f"C{pu}{pid}", prio, servers=[root] if draw(st.booleans()) else [])
    b.link("A", "B").boot()
    # "almost all of them in turn into the wait state": quiesce, so no PU is busy all run.
    b.advance(10)
    for pu in ("A", "B"):
        while b.running[pu] is not None:
            b.wait(pu)
    steps = draw(
        st.lists(st.tuples(st.integers(0, 6), st.integers(0, 10_000)), min_size=5, max_size=80)
    )
    for op, x in steps:
        b.advance(1 + x % 97)
        pu = "A" if x % 2 else "B"
        run = b.running[pu]
        local = [a for a in addresses if a[0] == pu]
        if op == 4 and b.on_wire():
            wire = b.on_wire()
            b.arrive(wire[x % len(wire)])
        elif op == 0 or run is None:
            # A job command, an alarm or a device: RCS wakes someone up.
            b.rcs(local[x % len(local)] if op else addresses[x % len(addresses)], bytes([x % 3]))
        elif op in (1, 4):
            known = sorted(run.known - {(run.pu, run.pid)})
            if known:
                b.send(pu, known[x % len(known)], bytes([x % 5]) * (x % 4))
        elif op == 2:
            b.wait(pu)
        elif op == 3:
            b.compute(pu, x % 50)
        elif op == 5 and x % 5 == 0:
            b.fault(pu)
        elif op == 6:
            b.alarm(pu, x)
    b.advance(10)
    return b.end()


@SETTINGS
@given(valid_traces())
def test_random_valid_traces_pass_every_invariant(events: list[Event]) -> None:
    report = verify(events)
    assert report.ok, [str(v) for r in report.invariants for v in r.violations]


def _indices(
    events: list[Event], k: str, pred: Callable[[Event], bool] = lambda e: True
) -> list[int]:
    return [i for i, e in enumerate(events) if kind(e) == k and pred(e)]


def _drop_deliver(ev: list[Event], i: int) -> list[Event]:
    return delete(ev, i)


def _dup_receive(ev: list[Event], i: int) -> list[Event]:
    return insert(ev, i + 1, ev[i])


def _bad_len(ev: list[Event], i: int) -> list[Event]:
    return replace(ev, i, len=getattr(ev[i], "len", 0) + 1)


def _bad_from(ev: list[Event], i: int) -> list[Event]:
    frm = getattr(ev[i], "from_", None)
    other = next(s for s in STATES if s != frm)
    return replace(ev, i, from_=other)


def _bad_wake(ev: list[Event], i: int) -> list[Event]:
    return replace(ev, i, msg=10**6)


def _gap(ev: list[Event], i: int) -> list[Event]:
    return [e for j, e in enumerate(ev) if j != i]


def _drop_wait_svc(ev: list[Event], i: int) -> list[Event]:
    e = ev[i]
    j = max(
        j
        for j in range(i)
        if kind(ev[j]) == "svc" and ev[j].pu == e.pu and _field(ev[j], "pid") == _field(e, "pid")
    )
    return delete(ev, j)


def _field(e: Event, name: str) -> object:
    return getattr(e, name, None)


MUTATIONS: dict[str, tuple[str, str, Callable[[Event], bool], Callable[..., list[Event]]]] = {
    "drop a delivery": ("msg_deliver", "exactly-once-delivery", lambda e: True, _drop_deliver),
    "receive twice": ("msg_receive", "exactly-once-delivery", lambda e: True, _dup_receive),
    "len off by one": ("msg_send", "message-length", lambda e: True, _bad_len),
    "wrong from state": (
        "state",
        "legal-transitions",
        lambda e: _field(e, "from_") is not None,
        _bad_from,
    ),
    "wake by a phantom message": (
        "state",
        "no-self-wake",
        lambda e: _field(e, "cause") == "message",
        _bad_wake,
    ),
    "seq gap": ("svc", "seq-gap-free", lambda e: True, _gap),
    "wait without the SVC": (
        "state",
        "wait-by-svc",
        lambda e: _field(e, "to") == "wait",
        _drop_wait_svc,
    ),
}


@SETTINGS
@given(valid_traces(), st.sampled_from(sorted(MUTATIONS)), st.integers(0, 10**6))
def test_every_mutation_is_caught(events: list[Event], name: str, pick: int) -> None:
    k, invariant, pred, mutate = MUTATIONS[name]
    hits = _indices(events, k, pred)
    if not hits:
        return
    mutated = mutate(events, hits[pick % len(hits)])
    report = verify(mutated)
    assert invariant in report.failed, (name, report.failed)


@SETTINGS
@given(valid_traces(), st.integers(0, 10**6))
def test_a_dropped_buffer_free_is_caught(events: list[Event], pick: int) -> None:
    # A buffer RCS reclaims from a faulted process was being processed: dropping that
    # free leaves a legitimately held buffer, so only the other frees are mutated.
    hits = [i for i in _indices(events, "buf_free") if kind(events[i - 1]) != "fault"]
    if not hits:
        return
    report = verify(delete(events, hits[pick % len(hits)]))
    assert "buffers-freed" in report.failed


@SETTINGS
@given(valid_traces())
def test_a_missing_run_end_is_caught(events: list[Event]) -> None:
    assert verify(events[:-1]).failed[:1] == ["log-complete"]


@SETTINGS
@given(valid_traces(), st.integers(1, 40))
def test_splitting_the_stream_changes_nothing(events: list[Event], cut: int) -> None:
    from yamabico.verify import Checker

    c = Checker()
    c.feed(iter(events[:cut]))
    c.feed(iter(events[cut:]))
    whole = verify(events)
    assert [r.to_dict() for r in c.report().invariants] == [r.to_dict() for r in whole.invariants]


@SETTINGS
@given(valid_traces(), st.integers(1, 10**6))
def test_a_log_cut_anywhere_fails_only_log_complete(events: list[Event], pick: int) -> None:
    # The end checks judge only what had settled before the last recorded instant.
    cut = events[: 1 + pick % (len(events) - 1)]
    assert verify(cut).failed == ["log-complete"]


@SETTINGS
@given(valid_traces(), st.integers(0, 10**6))
def test_a_link_rx_with_no_link_tx_is_reported_once(events: list[Event], pick: int) -> None:
    # The message is carried after all: exactly-once-delivery reports the missing
    # link_tx at the link_rx, and link-carries, which suspected the idle link, does not.
    carried = {getattr(e, "msg", None) for e in events if kind(e) == "link_rx"}
    hits = _indices(events, "link_tx", lambda e: _field(e, "msg") in carried)
    if not hits:
        return
    tx = hits[pick % len(hits)]
    mutated = delete(events, tx)
    msg = _field(events[tx], "msg")
    rx = next(i for i in _indices(mutated, "link_rx") if _field(mutated[i], "msg") == msg)
    got = {r.id: [v.seq for v in r.violations] for r in verify(mutated).invariants if r.count}
    assert got == {"exactly-once-delivery": [rx]}, got
