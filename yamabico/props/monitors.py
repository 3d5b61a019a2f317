"""Monitors: one per property, fed the events of its topics in log order.

A monitor is a scope (when the pattern applies) around a pattern (what must hold
there). Both follow HPL's meaning (``docs/properties.md`` has the decisions):

* a scope is open *between* its activator and its terminator: neither event is
  in it. ``globally`` and ``until Q`` open at the log's first event; ``after P``
  opens at the first P and stays open; ``after P until Q`` opens at each P while
  closed, closes at each Q while open (the event that closes one may open the next);
* ``within T`` is inclusive: an answer at exactly T after its trigger is in time;
  a deadline is *missed* when the log's clock passes it (the first event later
  than it, or ``run_end``), and the violation is dated at the deadline;
* an obligation still open when its scope closes is violated there; at the end of a
  complete log it is violated if it had no deadline, and *pending* (not a
  violation) if its deadline lies at or after the end, or if the log was cut short.

Monitors are incremental: :meth:`Monitor.on` takes one event, :meth:`Monitor.expire`
advances the clock, :meth:`Monitor.finish` ends the log. They never look back.

A monitor says which of its roles an event can still matter for (:attr:`Monitor.live`,
bits of :data:`ACTIVATOR`, :data:`TERMINATOR`, :data:`TRIGGER`, :data:`ANSWER`): a
closed ``after`` scope waits for its activator only, a ``causes`` with nothing pending
for its trigger only, a ``some`` that has found its event for nothing but its scope's
end. The checker shows a monitor an event only if a role the event can play is live;
an event shown to it that it does not need would change nothing.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from typing import Any, Final

from yamabico.props import language as L
from yamabico.props.compiler import Matcher, _get, compile_events
from yamabico.props.report import MAX_STORED, Point, PropertyResult, Witness

Rec = dict[str, Any]


#: Roles an event plays for a monitor (bits): the scope's activator and terminator,
#: the pattern's first event (the trigger) and its second (the answer, the required
#: predecessor, the forbidden event).
ACTIVATOR: Final = 1
TERMINATOR: Final = 2
TRIGGER: Final = 4
ANSWER: Final = 8


def fmt_us(us: int) -> str:
    """A duration as the language writes it: ``50 ms``, ``2 s``, ``150 us``."""
    if us % 1_000_000 == 0:
        return f"{us // 1_000_000} s"
    if us % 1_000 == 0:
        return f"{us // 1_000} ms"
    return f"{us} us"


def _matches(ms: tuple[Matcher, ...], topic: str, rec: Rec, bound: Rec | None) -> bool:
    for m in ms:  # a loop, not any(): this is the hot path
        if m.topic == topic:
            pred = m.pred
            if pred is None or pred(rec, bound):
                return True
    return False


def _key(rec: Rec, fields: tuple[tuple[str, ...], ...]) -> tuple[Any, ...]:
    out = []
    for path in fields:
        v = _get(rec, path)
        out.append(v if isinstance(v, int | float | str | bool) else repr(v))
    return tuple(out)


class Monitor:
    """Checks one property over a stream of events."""

    def __init__(
        self, prop: L.Property, on_violation: Callable[[Witness], None] | None = None
    ) -> None:
        self.prop = prop
        self.result = PropertyResult(prop.name, prop.text, prop.description, prop.where)
        self.on_violation = on_violation
        pat, scope = prop.pattern, prop.scope
        self.kind = pat.kind
        self.within = pat.within_us
        self.bound_n = pat.bound or 0
        self.activator = compile_events(prop, scope.activator) if scope.activator else ()
        self.terminator = compile_events(prop, scope.terminator) if scope.terminator else ()
        # The event that binds the alias comes first in time: A of "A causes B" and of
        # "A forbids B", A of "B requires A" (written second).
        # The alias is on the event written first; the one written second may read it
        # (HPL's rule): A of "A causes B" and "A forbids B", B of "B requires A".
        self.binder = compile_events(prop, pat.first)
        self.alias = pat.first.alias
        self.other = (
            compile_events(
                prop,
                pat.second,
                alias=self.alias,
                alias_topics=tuple(m.topic for m in self.binder),
            )
            if pat.second is not None
            else ()
        )
        self.uses_bound = any(m.uses_bound for m in self.other)
        # What tells two remembered earlier events apart: the fields a later test reads.
        self.bound_fields = tuple(sorted({f for m in self.other for f in m.bound_fields}))
        self.own_fields = tuple(sorted({f for m in self.other for f in m.own_fields}))
        self.topics = frozenset(
            m.topic for ms in (self.activator, self.terminator, self.binder, self.other) for m in ms
        )
        self.pattern_topics = frozenset(m.topic for m in (*self.binder, *self.other))
        self.other_topics = frozenset(m.topic for m in self.other)
        self.scope_kind = prop.scope.kind
        self.first_text = pat.first.text
        self.second_text = pat.second.text if pat.second is not None else ""
        self.opened = False  # the scope was ever open
        self.triggered = False  # the pattern's trigger happened in an open scope
        self.open = False
        self.open_at: Point | None = None
        self.next_deadline: int | None = None
        #: The roles an event can still matter for (bits); kept by :meth:`_set_live`.
        self.live = 0
        self._reset()
        self._set_live()

    def role_matchers(self) -> tuple[tuple[Matcher, int], ...]:
        """Every matcher of the property with its role (:data:`ACTIVATOR`, ...)."""
        return (
            *((m, ACTIVATOR) for m in self.activator),
            *((m, TERMINATOR) for m in self.terminator),
            *((m, TRIGGER) for m in self.binder),
            *((m, ANSWER) for m in self.other),
        )

    def _set_live(self) -> None:
        """Work out :attr:`live` from the scope and the pattern's state.

        Closed, a scope needs its activator if it may (re)open (``after P until Q`` at
        each P, ``after P`` at the first); open, its terminator and the pattern's
        events: a response's answers only while a trigger is pending, a prevention's
        forbidden events only while a trigger is remembered, an existence's event only
        until it is found (or its deadline passed).
        """
        if not self.open:
            reopen = self.scope_kind == L.AFTER_UNTIL or not self.opened
            self.live = ACTIVATOR if self.activator and reopen else 0
            return
        live = TERMINATOR if self.terminator else 0
        kind = self.kind
        if kind == L.RESPONSE:
            live |= TRIGGER | ANSWER if self.pending else TRIGGER
        elif kind == L.PREVENTION:
            live |= TRIGGER | ANSWER if self.history else TRIGGER
        elif kind == L.PRECEDENCE:
            live |= TRIGGER | ANSWER  # every possible predecessor is remembered
        elif kind == L.EXISTENCE:
            live |= 0 if self.found or self.done else TRIGGER
        else:
            live |= TRIGGER
        self.live = live

    # -- the scope ---------------------------------------------------------

    def start(self, first: Point) -> None:
        """The log's first event: ``globally`` and ``until`` open here."""
        if self.prop.scope.kind in (L.GLOBALLY, L.UNTIL):
            self._open(first)
        self._set_live()

    def on(self, topic: str, rec: Rec, pt: Point) -> None:
        """One event of one of :attr:`topics`, in log order (after :meth:`expire`)."""
        if self.open:
            if self.terminator and _matches(self.terminator, topic, rec, None):
                self._close(pt)
                if self.scope_kind == L.AFTER_UNTIL and _matches(self.activator, topic, rec, None):
                    self._open(pt)
            elif topic in self.pattern_topics:
                self._event(topic, rec, pt)
        elif (
            self.activator
            and (self.scope_kind == L.AFTER_UNTIL or not self.opened)
            and _matches(self.activator, topic, rec, None)
        ):
            self._open(pt)
        self._set_live()

    def _open(self, pt: Point) -> None:
        self.open = True
        self.opened = True
        self.open_at = pt
        self._reset()
        if self.kind == L.EXISTENCE and self.within is not None:
            self.next_deadline = pt.t + self.within
        self.found = False

    def _close(self, pt: Point) -> None:
        self.open = False
        if self.kind == L.EXISTENCE and not self.found and not self.done:
            assert self.open_at is not None
            self._violate(
                self.open_at,
                f"no {self.first_text} in the scope opened here; it closed at seq {pt.seq}",
                pt.t,
                scope=pt,
            )
        elif self.kind == L.RESPONSE:
            for _deadline, a_pt, _rec in self.pending:
                self._violate(
                    a_pt,
                    f"no {self.second_text} before the scope closed at seq {pt.seq}",
                    pt.t,
                    scope=pt,
                    bound=self._bound(a_pt),
                )
        self._reset()

    def _reset(self) -> None:
        self.pending: deque[tuple[int | None, Point, Rec]] = deque()
        self.history: dict[tuple[Any, ...], tuple[Point, Rec, str]] = {}
        self.times: deque[Point] = deque()
        self.found = False
        self.done = False
        self.next_deadline = None

    # -- the pattern -------------------------------------------------------

    def _bound(self, pt: Point) -> tuple[tuple[str, Point], ...]:
        return ((self.alias, pt),) if self.alias is not None else ()

    def _event(self, topic: str, rec: Rec, pt: Point) -> None:
        kind = self.kind
        if kind == L.ABSENCE:
            self.triggered = True
            if _matches(self.binder, topic, rec, None):
                assert self.open_at is not None
                if self.within is None or pt.t - self.open_at.t <= self.within:
                    where = "" if self.within is None else f" within {fmt_us(self.within)}"
                    self._violate(pt, f"{self.first_text} happened{where} in the scope", pt.t)
        elif kind == L.EXISTENCE:
            self.triggered = True
            if not self.found and not self.done and _matches(self.binder, topic, rec, None):
                self.found = True
                self.next_deadline = None
        elif kind == L.BOUNDED:
            self.triggered = True
            if _matches(self.binder, topic, rec, None):
                times = self.times
                times.append(pt)
                assert self.within is not None
                while pt.t - times[0].t > self.within:
                    times.popleft()
                if len(times) > self.bound_n:
                    self._violate(
                        pt,
                        f"{len(times)} of {self.first_text} within {fmt_us(self.within)} "
                        f"(from seq {times[0].seq}), more than {self.bound_n}",
                        pt.t,
                        bound=(("first", times[0]),),
                    )
        elif kind == L.RESPONSE:
            if self.pending and topic in self.other_topics:
                if self.uses_bound:
                    self.pending = deque(
                        p for p in self.pending if not _matches(self.other, topic, rec, p[2])
                    )
                elif _matches(self.other, topic, rec, None):
                    self.pending.clear()
                self._set_deadline()
            if _matches(self.binder, topic, rec, None):
                self.triggered = True
                deadline = None if self.within is None else pt.t + self.within
                self.pending.append((deadline, pt, rec))
                if self.next_deadline is None and deadline is not None:
                    self.next_deadline = deadline
        elif kind == L.PREVENTION:  # A (binder) forbids B (other, may read @A)
            if topic in self.other_topics:
                hit = self._earlier(pt, lambda a_rec, _t: _matches(self.other, topic, rec, a_rec))
                if hit is not None:
                    self._violate(
                        pt,
                        f"{self.second_text} came {fmt_us(pt.t - hit.t)} after "
                        f"{self.first_text} (seq {hit.seq})",
                        pt.t,
                        bound=((self.alias or "A", hit),),
                    )
            if _matches(self.binder, topic, rec, None):
                self.triggered = True
                self.history[_key(rec, self.bound_fields)] = (pt, rec, topic)
        else:  # PRECEDENCE: B (binder, may be aliased) requires an earlier A (other)
            if _matches(self.binder, topic, rec, None):
                self.triggered = True
                hit = self._earlier(
                    pt, lambda a_rec, a_topic: _matches(self.other, a_topic, a_rec, rec)
                )
                if hit is None:
                    where = "" if self.within is None else f" within {fmt_us(self.within)}"
                    self._violate(pt, f"no {self.second_text} before it{where} in the scope", pt.t)
            for m in self.other:
                if m.topic == topic and (m.uses_bound or m.pred is None or m.pred(rec, None)):
                    self.history[(topic, *_key(rec, self.own_fields))] = (pt, rec, topic)
                    break

    def _earlier(self, pt: Point, test: Callable[[Rec, str], bool]) -> Point | None:
        """The latest remembered earlier event within the window that passes ``test``;
        the ones that fell out of the window are forgotten."""
        stale = []
        found: Point | None = None
        for key, (a_pt, a_rec, a_topic) in self.history.items():
            if self.within is not None and pt.t - a_pt.t > self.within:
                stale.append(key)
            elif test(a_rec, a_topic) and (found is None or a_pt.seq > found.seq):
                found = a_pt
        for key in stale:
            del self.history[key]
        return found

    def _set_deadline(self) -> None:
        self.next_deadline = self.pending[0][0] if self.pending else None

    # -- the clock and the end ---------------------------------------------

    def expire(self, t: int) -> None:
        """The log's clock reached ``t``: report every deadline before it."""
        if self.kind == L.EXISTENCE:
            deadline = self.next_deadline
            if deadline is not None and deadline < t:
                self.next_deadline = None
                if not self.found and not self.done:
                    assert self.open_at is not None and self.within is not None
                    self.done = True
                    self._violate(
                        self.open_at,
                        f"no {self.first_text} within {fmt_us(self.within)} of the scope's start",
                        deadline,
                        deadline=deadline,
                    )
                self._set_live()
            return
        pending = self.pending
        while pending and pending[0][0] is not None and pending[0][0] < t:
            deadline, a_pt, _rec = pending.popleft()
            assert deadline is not None and self.within is not None
            self._violate(
                a_pt,
                f"no {self.second_text} within {fmt_us(self.within)} (deadline t={deadline} us)",
                deadline,
                deadline=deadline,
                bound=self._bound(a_pt),
            )
        self._set_deadline()
        self._set_live()

    def roles(self) -> tuple[Matcher, ...]:
        """Every matcher of the property: scope and pattern events."""
        return (*self.activator, *self.terminator, *self.binder, *self.other)

    def finish(
        self, t_end: int, complete: bool, seen: frozenset[str] | None = None
    ) -> PropertyResult:
        """The log ended at ``t_end``; ``complete``: it ends with ``run_end``.

        ``seen``: the topics the log had (for the vacuity of ``no`` and ``at most``,
        which are triggered by their topic occurring at all); by default, the topics
        this monitor was shown in its scope.
        """
        self.expire(t_end)
        if self.open:
            if self.kind == L.EXISTENCE and not self.found and not self.done:
                if complete and self.within is None:
                    assert self.open_at is not None
                    self._violate(
                        self.open_at, f"no {self.first_text} by the end of the run", t_end
                    )
                else:
                    self.result.pending += 1
            elif self.kind == L.RESPONSE:
                for deadline, a_pt, _rec in self.pending:
                    if complete and deadline is None:
                        self._violate(
                            a_pt,
                            f"no {self.second_text} by the end of the run",
                            t_end,
                            bound=self._bound(a_pt),
                        )
                    else:
                        self.result.pending += 1
                self.pending.clear()
        r = self.result
        trigger_seen = self.triggered or self.kind == L.EXISTENCE
        if seen is not None and self.kind in (L.ABSENCE, L.BOUNDED):
            trigger_seen = any(m.topic in seen for m in self.binder)
        r.vacuous = r.count == 0 and not (self.opened and trigger_seen)
        r.details["scope_opened"] = self.opened
        return r

    def _violate(
        self,
        trigger: Point,
        message: str,
        at_t: int,
        *,
        deadline: int | None = None,
        scope: Point | None = None,
        bound: tuple[tuple[str, Point], ...] = (),
    ) -> None:
        w = Witness(self.prop.name, trigger, message, at_t, deadline, scope, bound)
        r = self.result
        r.count += 1
        if len(r.violations) < MAX_STORED:
            r.violations.append(w)
        if self.on_violation is not None:
            self.on_violation(w)
