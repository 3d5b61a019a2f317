"""The handlers' common-case tests against each rule as the paper and the contract state it.

Several handlers first test, in one expression, the case where their rule holds, and
call the rule's full code only otherwise (docs/invariants.md, "The common case
first"). Each test here compares a rule's verdict over all its inputs with a
reference written from its definition, so a shortcut that lets a wrong event through,
or fails a right one, fails here; each also plants such a shortcut to show it would.
"""

from __future__ import annotations

import re

import networkx as nx
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.verify.builder import baseline, find, replace
from yamabico.trace.events import ACTIVE, RUNNING, WAIT, State
from yamabico.verify import Checker, hierarchy, messages, procs, verify
from yamabico.verify import invariants as inv
from yamabico.verify.occupancy import Occupancy
from yamabico.verify.state import FAULTED, ProcState, PUState

# -- message-length: "The length of a message should be from 0 to 255" ------------------------

_HEX = re.compile(r"(?:[0-9a-f]{2})*")


def _length_holds(n: int, data: str, key: int | None) -> bool:
    """The rule as docs/trace-format.md states it: len in 0..255, data its bytes in
    lowercase hex, key the first byte (None for an empty message)."""
    if not 0 <= n <= 255 or len(data) != 2 * n or _HEX.fullmatch(data) is None:
        return False
    return key == (int(data[:2], 16) if n else None)


_payloads = st.one_of(
    st.binary(max_size=4).map(lambda b: (len(b), b.hex(), b[0] if b else None)),
    st.tuples(
        st.integers(-2, 258),
        st.text(alphabet="0123456789abcdefABCDEFxyz ", max_size=8),
        st.none() | st.integers(-1, 256),
    ),
)


@settings(max_examples=400, deadline=None)
@given(_payloads)
def test_message_length_judges_every_payload_as_the_rule_says(
    payload: tuple[int, str, int | None],
) -> None:
    n, data, key = payload
    events = baseline()
    i = find(events, "msg_send")
    events = replace(events, i, len=n, data=data, key=key)
    got = verify(events, only=["message-length"]).invariants[0].ok
    assert got == _length_holds(n, data, key)


def test_the_payload_comparison_catches_uppercase_let_through(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    events = replace(baseline(), find(baseline(), "msg_send"), len=1, data="0a", key=10)
    assert verify(events, only=["message-length"]).invariants[0].ok == _length_holds(1, "0a", 10)
    monkeypatch.setattr(messages, "_HEX_DIGITS", "0123456789abcdefABCDEF")  # a planted fault
    events = replace(events, find(events, "msg_send"), data="0A")
    assert verify(events, only=["message-length"]).invariants[0].ok != _length_holds(1, "0A", 10)


# -- legal-transitions: Figure 4 -------------------------------------------------------------

#: Figure 4, as docs/invariants.md lists it: (from, to) -> its one cause.
FIGURE_4 = {
    (None, ACTIVE): "boot",
    (ACTIVE, RUNNING): "dispatch",
    (RUNNING, ACTIVE): "preempt",
    (RUNNING, WAIT): "wait",
    (WAIT, ACTIVE): "message",
}
_STATES = [None, ACTIVE, RUNNING, WAIT, FAULTED]
_CAUSES = ["boot", "dispatch", "preempt", "wait", "message", "fault"]


def _unit_with(state: str | None) -> tuple[Checker, ProcState]:
    c = Checker()
    unit = c.pu("pu0")
    p = ProcState("pu0", 1, "p1", 1, 0, [], [])
    unit.procs[1] = p
    p.state = state
    if state == RUNNING:
        unit.running = p
    elif state == ACTIVE:
        unit.active[1] = p
    return c, p


@settings(max_examples=300, deadline=None)
@given(
    st.sampled_from(_STATES),
    st.sampled_from(_STATES),
    st.sampled_from([ACTIVE, RUNNING, WAIT]),
    st.sampled_from(_CAUSES),
)
def test_a_transition_is_legal_exactly_as_figure_4_says(
    tracked: str | None, frm: str | None, to: str, cause: str
) -> None:
    c, _ = _unit_with(tracked)
    ev = State(seq=1, t=0, pu="pu0", pid=1, from_=frm, to=to, cause=cause)
    procs.on_state(c, ev)
    legal = tracked != FAULTED and frm == tracked and FIGURE_4.get((frm, to)) == cause
    assert (c.counts[inv.LEGAL_TRANSITIONS] == 0) == legal


def test_the_transition_comparison_catches_an_edge_figure_4_lacks(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setitem(procs.EDGES, (WAIT, RUNNING), "dispatch")  # a planted fault
    c, _ = _unit_with(WAIT)
    procs.on_state(c, State(seq=1, t=0, pu="pu0", pid=1, from_=WAIT, to=RUNNING, cause="dispatch"))
    assert c.counts[inv.LEGAL_TRANSITIONS] == 0  # let through, where Figure 4 has no such edge
    assert FIGURE_4.get((WAIT, RUNNING)) is None


# -- priority-dispatch: "the highest priority process is selected to be in running state" --


@settings(max_examples=300, deadline=None)
@given(st.none() | st.integers(0, 5), st.lists(st.integers(0, 5), min_size=1, max_size=4))
def test_dispatch_is_judged_as_the_rule_says(running: int | None, active: list[int]) -> None:
    c = Checker()
    unit = PUState("pu0", Occupancy(c.window_us, 0))
    c.pus["pu0"] = unit
    for pid, prio in enumerate(active, 1):
        unit.active[pid] = unit.procs[pid] = ProcState("pu0", pid, f"p{pid}", prio, 0, [], [])
    if running is not None:
        unit.running = unit.procs[9] = ProcState("pu0", 9, "r", running, 0, [], [])
    c.close_instant(unit, 0, check=True)
    holds = running is not None and max(active) <= running
    assert (c.counts[inv.PRIORITY_DISPATCH] == 0) == holds


def test_the_dispatch_comparison_catches_a_rule_never_asked(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setattr(procs, "check_dispatch", lambda c, unit, t0: None)  # a planted fault
    c = Checker()
    unit = PUState("pu0", Occupancy(c.window_us, 0))
    c.pus["pu0"] = unit
    unit.active[1] = unit.procs[1] = ProcState("pu0", 1, "p1", 3, 0, [], [])
    c.close_instant(unit, 0, check=True)  # idle while p1 is active: the rule fails
    assert c.counts[inv.PRIORITY_DISPATCH] == 0


# -- hierarchy-acyclic: no process is its own ancestor --------------------------------------


def _declared(edges: list[tuple[int, int]], n: int) -> Checker:
    c = Checker()
    unit = c.pu("pu0")
    for pid in range(1, n + 1):
        children = [("pu0", b) for a, b in edges if a == pid]
        unit.procs[pid] = ProcState("pu0", pid, f"p{pid}", 1, pid, children, [])
    return c


def _edges(n: int) -> st.SearchStrategy[list[tuple[int, int]]]:
    # pids up to n + 1: a child no proc event declared is a leaf
    return st.lists(st.tuples(st.integers(1, n), st.integers(1, n + 1)), max_size=8)


@settings(max_examples=300, deadline=None)
@given(st.integers(1, 6).flatmap(lambda n: st.tuples(st.just(n), _edges(n))))
def test_the_search_finds_a_cycle_exactly_when_networkx_does(
    graph: tuple[int, list[tuple[int, int]]],
) -> None:
    n, edges = graph
    c = _declared(edges, n)
    g = hierarchy.declared_hierarchy(c)
    assert hierarchy.acyclic(c) == nx.is_directed_acyclic_graph(g)


def test_the_cycle_comparison_catches_a_search_that_finds_none(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    c = _declared([(1, 2), (2, 1)], 2)
    assert not hierarchy.acyclic(c)
    monkeypatch.setattr(hierarchy, "acyclic", lambda c: True)  # a planted fault
    assert hierarchy.acyclic(c) != nx.is_directed_acyclic_graph(hierarchy.declared_hierarchy(c))
    hierarchy.check(c)
    assert c.counts[inv.HIERARCHY_ACYCLIC] == 0  # the cycle then goes unreported
