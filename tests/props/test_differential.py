"""Our monitors against the all-in-memory reference checker (tests/props/reference.py):
random traces, random response/absence/precedence/prevention properties under each
scope, the same violations (triggers and when each became known), so the same first."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from tests.props.reference import Ev, violations
from tests.props.traces import SCOPES, ev
from yamabico.props import check
from yamabico.trace.events import Event, Fault, RunEnd

SYMS = "abpq"

WORDS = {
    "absence": "no {a}",
    "response": "{a} causes {b}",
    "precedence": "{b} requires {a}",
    "prevention": "{a} forbids {b}",
}


@st.composite
def traces(draw: st.DrawFn) -> tuple[list[Ev], int]:
    n = draw(st.integers(0, 14))
    t = 0
    out: list[Ev] = []
    for _ in range(n):
        t += draw(st.sampled_from([0, 1000, 3000, 5000, 9999, 10000, 10001, 20000]))
        out.append(Ev(draw(st.sampled_from(SYMS)), t))
    t_end = t + draw(st.sampled_from([0, 1, 5000, 10000, 30000]))
    return out, t_end


@settings(max_examples=300, deadline=None)
@given(
    data=traces(),
    scope=st.sampled_from(sorted(SCOPES)),
    pattern=st.sampled_from(sorted(WORDS)),
    a=st.sampled_from(SYMS),
    b=st.sampled_from(SYMS),
    within=st.sampled_from([None, 0, 5000, 10000]),
)
def test_monitors_agree_with_the_reference(
    data: tuple[list[Ev], int], scope: str, pattern: str, a: str, b: str, within: int | None
) -> None:
    evs, t_end = data
    events: list[Event] = [
        Fault(seq=i, t=e.t, pu="brain", pid=1, error=e.sym) for i, e in enumerate(evs)
    ]
    events.append(RunEnd(seq=len(evs), t=t_end, pu="brain", reason="duration", t_end=t_end))
    text = WORDS[pattern].format(a=ev(a), b=ev(b))
    if within is not None:
        text += f" within {within} us"
    result = check(events, f"{SCOPES[scope]}: {text}").results[0]
    got = sorted((w.seq, w.at_t) for w in result.violations)
    assert got == violations(evs, t_end, scope, pattern, a, b, within)
