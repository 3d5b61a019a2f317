"""Each pattern under each scope: a passing and a failing hand-written trace.

A case is (scope, pattern, trace, the times [ms] of the violations' triggers).
"""

from __future__ import annotations

import pytest

from tests.props.traces import SCOPES, A, B, P, trace
from yamabico.props import PropsChecker, Witness, check, parse
from yamabico.trace.events import Fault

CASES: list[tuple[str, str, str, list[float]]] = [
    # absence: no a
    ("globally", f"no {A}", "b@1 b@2", []),
    ("globally", f"no {A}", "b@1 a@2", [2]),
    ("after", f"no {A}", "a@1 p@2 b@3", []),
    ("after", f"no {A}", "a@1 p@2 a@3", [3]),
    ("until", f"no {A}", "b@1 q@2 a@3", []),
    ("until", f"no {A}", "a@1 q@2", [1]),
    ("after-until", f"no {A}", "a@1 p@2 b@3 q@4 a@5", []),
    ("after-until", f"no {A}", "p@1 q@2 a@3 p@4 a@5 q@6", [5]),
    ("globally", f"no {A} within 10 ms", "b@0 a@10.001", []),
    ("globally", f"no {A} within 10 ms", "b@0 a@10", [10]),
    # existence: some a
    ("globally", f"some {A}", "b@1 a@2", []),
    ("globally", f"some {A}", "b@1 b@2", [1]),
    ("after", f"some {A}", "p@1 a@2", []),
    ("after", f"some {A}", "a@1 p@2 b@3", [2]),
    ("until", f"some {A}", "a@1 q@2", []),
    ("until", f"some {A}", "b@1 q@2 a@3", [1]),
    ("after-until", f"some {A}", "p@1 a@2 q@3 b@4", []),
    ("after-until", f"some {A}", "p@1 a@2 q@3 p@4 q@5", [4]),
    ("globally", f"some {A} within 10 ms", "b@0 a@10", []),
    ("globally", f"some {A} within 10 ms", "b@0 a@10.001", [0]),
    # bounded existence: at most 2 a within 10 ms
    ("globally", f"at most 2 {A} within 10 ms", "a@0 a@5 a@10.001", []),
    ("globally", f"at most 2 {A} within 10 ms", "a@0 a@5 a@10", [10]),
    ("after", f"at most 2 {A} within 10 ms", "a@0 a@1 a@2 p@3 a@4 a@5", []),
    ("after", f"at most 2 {A} within 10 ms", "p@0 a@1 a@2 a@3", [3]),
    ("until", f"at most 2 {A} within 10 ms", "a@1 a@2 q@3 a@4 a@5", []),
    ("until", f"at most 2 {A} within 10 ms", "a@1 a@2 a@3 q@4", [3]),
    ("after-until", f"at most 2 {A} within 10 ms", "p@0 a@1 a@2 q@3 p@4 a@5 a@6 q@7", []),
    ("after-until", f"at most 2 {A} within 10 ms", "p@0 a@1 q@2 a@3 p@4 a@5 a@6 a@7", [7]),
    # response: a causes b within 10 ms
    ("globally", f"{A} causes {B} within 10 ms", "a@0 b@10", []),
    ("globally", f"{A} causes {B} within 10 ms", "a@0 b@10.001", [0]),
    ("after", f"{A} causes {B} within 10 ms", "a@0 p@1 a@2 b@3", []),
    ("after", f"{A} causes {B} within 10 ms", "a@0 p@1 a@2 q@20", [2]),
    ("until", f"{A} causes {B} within 10 ms", "a@0 b@1 q@2 a@3", []),
    ("until", f"{A} causes {B} within 10 ms", "a@0 q@1 b@2", [0]),
    ("after-until", f"{A} causes {B} within 10 ms", "p@0 a@1 b@2 q@3 a@4", []),
    ("after-until", f"{A} causes {B} within 10 ms", "p@0 a@1 q@2 b@3", [1]),
    ("globally", f"{A} causes {B}", "a@0 b@100", []),
    ("globally", f"{A} causes {B}", "a@0 b@1 a@2", [2]),
    # precedence: b requires a within 10 ms
    ("globally", f"{B} requires {A} within 10 ms", "a@0 b@10", []),
    ("globally", f"{B} requires {A} within 10 ms", "a@0 b@10.001", [10.001]),
    ("after", f"{B} requires {A} within 10 ms", "a@0 p@1 a@2 b@3", []),
    ("after", f"{B} requires {A} within 10 ms", "a@0 p@1 b@2", [2]),
    ("until", f"{B} requires {A} within 10 ms", "a@0 b@1 q@2 b@3", []),
    ("until", f"{B} requires {A} within 10 ms", "b@0 q@1", [0]),
    ("after-until", f"{B} requires {A} within 10 ms", "p@0 a@1 b@2 q@3 b@4", []),
    ("after-until", f"{B} requires {A} within 10 ms", "p@0 a@1 q@2 p@3 b@4", [4]),
    # prevention: a forbids b within 10 ms
    ("globally", f"{A} forbids {B} within 10 ms", "a@0 b@10.001", []),
    ("globally", f"{A} forbids {B} within 10 ms", "a@0 b@10", [10]),
    ("after", f"{A} forbids {B} within 10 ms", "a@0 p@1 b@2", []),
    ("after", f"{A} forbids {B} within 10 ms", "p@0 a@1 b@2", [2]),
    ("until", f"{A} forbids {B} within 10 ms", "b@0 q@1 a@2 b@3", []),
    ("until", f"{A} forbids {B} within 10 ms", "a@0 b@1 q@2", [1]),
    ("after-until", f"{A} forbids {B} within 10 ms", "p@0 a@1 q@2 p@3 b@4", []),
    ("after-until", f"{A} forbids {B} within 10 ms", "p@0 a@1 b@2 q@3", [2]),
]


@pytest.mark.parametrize(("scope", "pattern", "text", "expected"), CASES)
def test_pattern_under_scope(scope: str, pattern: str, text: str, expected: list[float]) -> None:
    report = check(trace(text, end_ms=30), f"{SCOPES[scope]}: {pattern}")
    (result,) = report.results
    assert [v.t / 1000 for v in result.violations] == expected
    assert result.ok is (not expected)


def test_missed_deadline_is_reported_when_the_clock_passes_it() -> None:
    found: list[Witness] = []
    checker = PropsChecker(parse(f"globally: {A} causes {B} within 10 ms"), found.append)
    fed = 0
    for event in trace("a@0 c@5 c@10 c@12 c@40"):
        checker.event(event)
        fed += 1
        if found:
            break
    assert fed == 4  # reported at c@12, the first event past the deadline, not at c@40
    (w,) = found
    assert (w.t, w.at_t, w.deadline) == (0, 10_000, 10_000)


def test_missed_deadline_is_reported_at_run_end() -> None:
    report = check(trace("a@0", end_ms=50), f"globally: {A} causes {B} within 10 ms")
    (w,) = report.results[0].violations
    assert (w.t, w.at_t) == (0, 10_000)


def test_a_deadline_at_or_after_the_end_is_pending_not_violated() -> None:
    report = check(trace("a@0", end_ms=10), f"globally: {A} causes {B} within 10 ms")
    result = report.results[0]
    assert result.ok and result.pending == 1


def test_an_unanswered_trigger_with_no_deadline_fails_at_run_end_only_if_complete() -> None:
    prop = f"globally: {A} causes {B}"
    assert not check(trace("a@0 c@5"), prop).ok
    cut = check(trace("a@0 c@5", complete=False), prop)
    assert cut.ok and not cut.complete and cut.results[0].pending == 1
    assert cut.problem == "the log does not end with run_end"


def test_alias_carries_a_field_to_the_later_event() -> None:
    prop = 'globally: fault as R {error = "a"} causes fault {pid = @R.pid and error = "b"}'
    same = trace("a@0 b@1")
    other = [*same[:1], Fault(seq=1, t=1000, pu="brain", pid=2, error="b"), same[-1]]
    assert check(same, prop).ok
    (w,) = check(other, prop).results[0].violations
    assert w.bound[0][0] == "R" and w.bound[0][1].seq == 0


def test_vacuous_when_the_trigger_or_the_scope_never_happens() -> None:
    events = trace("b@0 b@1")
    assert check(events, f"globally: {A} causes {B}").results[0].vacuous
    assert check(events, f"after {P}: no {B}").results[0].vacuous
    assert check(events, "globally: no /sim/pose {clearance < 0.05}").results[0].vacuous
    assert not check(events, f"globally: no {A}").results[0].vacuous  # fault occurs
    assert not check(events, f"globally: {B} causes {B}").results[0].vacuous


def test_the_event_that_closes_a_scope_may_open_the_next() -> None:
    # "after p until p": each p ends one scope and starts the next (start/stop alternation):
    # the scope from p@2 closes at p@3 with no a, the one from p@3 is open at the end.
    report = check(trace("p@0 a@1 p@2 p@3"), f"after {P} until {P}: some {A}")
    assert [v.t / 1000 for v in report.results[0].violations] == [2, 3]
