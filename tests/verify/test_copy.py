"""``Checker.copy``: a checker in the same state, sharing nothing that changes.

A copy taken after any prefix of a log, fed the rest, must give the report of the
whole log, and so must the original fed the rest after it (feeding one leaves the
other as it was). The copy is also compared field by field with ``copy.deepcopy``
of the same checker, links between its records included, so a field the copy
forgets, or a record it shares with its original, fails here.
"""

from __future__ import annotations

import copy
from collections import deque
from typing import Any

import msgspec
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.verify.builder import baseline, delete, find, rounds
from yamabico.fuzz.scenario import FuzzScenario, build_machine
from yamabico.fuzz.strategies import GenConfig, machines
from yamabico.trace.events import Event
from yamabico.trace.sink import ListSink
from yamabico.verify import Checker, copying, verify
from yamabico.verify.report import Violation

SMALL = GenConfig(max_pus=3, max_processes=4, max_ops=10, max_jobs=2)

#: Lists a process is declared with and never changes: shared by design.
_SHARED_FIELDS = frozenset({"children", "servers"})


def _run(scenario: FuzzScenario) -> list[Event]:
    sink = ListSink()
    build_machine(scenario, seed=0, sink=sink).run(20_000, max_events=5_000)
    return sink.events


def _dump(obj: Any, seen: dict[int, int]) -> Any:
    """A value-for-value picture of ``obj``, each shared record named by first visit."""
    if obj is None or isinstance(obj, int | float | str):
        return obj
    if isinstance(obj, msgspec.Struct | Violation) or callable(obj):
        return ("atom", obj)  # immutable, or a function: compared as it is
    if isinstance(obj, tuple):
        return ("tuple", [_dump(x, seen) for x in obj])
    if id(obj) in seen:
        return ("ref", seen[id(obj)])
    seen[id(obj)] = len(seen)
    if isinstance(obj, list | deque):
        return (type(obj).__name__, [_dump(x, seen) for x in obj])
    if isinstance(obj, dict):
        return ("dict", [(_dump(k, seen), _dump(v, seen)) for k, v in obj.items()])
    if isinstance(obj, set):
        return ("set", sorted(obj))
    names = sorted(vars(obj)) if hasattr(obj, "__dict__") else sorted(type(obj).__slots__)
    return (type(obj).__name__, [(n, _dump(getattr(obj, n), seen)) for n in names])


def _mutables(obj: Any, out: dict[int, Any]) -> dict[int, Any]:
    """Every mutable object reachable from ``obj`` (but the declared address lists)."""
    if obj is None or isinstance(obj, int | float | str | msgspec.Struct | Violation):
        return out
    if callable(obj) or id(obj) in out:
        return out
    if isinstance(obj, tuple):
        for x in obj:
            _mutables(x, out)
        return out
    out[id(obj)] = obj
    if isinstance(obj, list | deque | set):
        for x in obj:
            _mutables(x, out)
    elif isinstance(obj, dict):
        for k, v in obj.items():
            _mutables(k, out)
            _mutables(v, out)
    else:
        names = vars(obj) if hasattr(obj, "__dict__") else type(obj).__slots__
        for n in names:
            if n not in _SHARED_FIELDS:
                _mutables(getattr(obj, n), out)
    return out


def _check_copy(events: list[Event], mark: int) -> None:
    whole = verify(events).to_dict()
    original = Checker()
    original.feed(events[:mark])
    twin = original.copy()
    assert _dump(twin, {}) == _dump(copy.deepcopy(original), {})
    shared = _mutables(original, {}).keys() & _mutables(twin, {}).keys()
    assert not shared, [type(_mutables(original, {})[i]).__name__ for i in shared]
    twin.feed(events[mark:])
    assert twin.report().to_dict() == whole
    original.feed(events[mark:])  # after the copy was fed: it is still at the mark
    assert original.report().to_dict() == whole


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(machines(SMALL), st.data())
def test_a_copy_goes_on_as_its_original_would(scenario: FuzzScenario, data: st.DataObject) -> None:
    events = _run(scenario)
    _check_copy(events, data.draw(st.integers(0, len(events))))


def test_a_copy_of_a_failing_log_keeps_its_violations() -> None:
    events = rounds(3)
    events = delete(events, find(events, "msg_deliver", 1))  # a lost delivery
    assert not verify(events).ok
    for mark in (0, len(events) // 3, len(events) // 2, len(events)):
        _check_copy(events, mark)


def test_a_copy_of_a_finished_checker_is_finished() -> None:
    c = Checker()
    c.feed(baseline())
    c.report()
    with pytest.raises(RuntimeError):
        c.copy().report()


def test_the_check_catches_a_copy_that_shares_its_state(monkeypatch: pytest.MonkeyPatch) -> None:
    # A planted fault: the progress rules' bookkeeping handed over instead of copied.
    monkeypatch.setattr(copying, "_copy_progress", lambda pr: pr)
    with pytest.raises(AssertionError):
        _check_copy(rounds(3), 40)


def test_the_check_catches_a_copy_that_forgets_a_field(monkeypatch: pytest.MonkeyPatch) -> None:
    # A planted fault: the copy of a process forgets how many messages wait for it.
    real = copying._copy_proc

    def forgetful(p: Any) -> Any:
        q = real(p)
        q.queued = 0
        return q

    monkeypatch.setattr(copying, "_copy_proc", forgetful)
    events = rounds(3)
    mark = next(i for i in range(len(events)) if _queued_at(events, i))
    with pytest.raises(AssertionError):
        _check_copy(events, mark)


def _queued_at(events: list[Event], i: int) -> bool:
    c = Checker()
    c.feed(events[:i])
    return any(p.queued for u in c.pus.values() for p in u.procs.values())
