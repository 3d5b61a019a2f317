"""Check a property against the topics and fields it names, and compile its predicates.

A predicate becomes one Python function ``pred(rec, bound) -> bool`` (generated
source, compiled once): ``rec`` is the event's field dict (:mod:`yamabico.props.topics`),
``bound`` the field dict of the event its alias bound, or None.

Semantics of a predicate, decided here because HPL leaves them to its monitors:
a field the event does not have (a message with no such parameter) is *missing*;
a comparison with a missing value, or between a number and a string, is false,
and ``not`` negates that false. Numbers compare as numbers (``1 = 1.0``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from yamabico.props import language as L
from yamabico.props import topics
from yamabico.props.parser import PropertyError

Pred = Callable[[dict[str, Any], dict[str, Any] | None], bool]

_MISSING = object()
_Lazy = topics.Lazy


def _get(rec: dict[str, Any] | None, path: tuple[str, ...]) -> Any:
    value: Any = rec
    for part in path:
        if not isinstance(value, dict):
            return _MISSING
        value = value.get(part, _MISSING)
        if value is None:
            return _MISSING
        if type(value) is _Lazy:  # a message's args, decoded when first read
            value = value.value()
    return value


def _order(op: str) -> Callable[[Any, Any], bool]:
    def cmp(a: Any, b: Any) -> bool:
        if a is _MISSING or b is _MISSING:
            return False
        if isinstance(a, str) != isinstance(b, str):
            return False
        try:
            return bool(
                a < b if op == "<" else a <= b if op == "<=" else a > b if op == ">" else a >= b
            )
        except TypeError:
            return False

    return cmp


def _eq(a: Any, b: Any) -> bool:
    if a is _MISSING or b is _MISSING:
        return False
    if isinstance(a, bool) != isinstance(b, bool):
        return False
    return bool(a == b)


def _ne(a: Any, b: Any) -> bool:
    if a is _MISSING or b is _MISSING:
        return False
    return not _eq(a, b)


def _arith(op: str) -> Callable[[Any, Any], Any]:
    def f(a: Any, b: Any) -> Any:
        if not isinstance(a, int | float) or not isinstance(b, int | float):
            return _MISSING
        if isinstance(a, bool) or isinstance(b, bool):
            return _MISSING
        if op == "+":
            return a + b
        if op == "-":
            return a - b
        if op == "*":
            return a * b
        return _MISSING if b == 0 else a / b

    return f


def _in(value: Any, items: tuple[Any, ...]) -> bool:
    return value is not _MISSING and any(_eq(value, i) for i in items)


def _in_range(value: Any, lo: Any, hi: Any, lo_open: bool, hi_open: bool) -> bool:
    if not isinstance(value, int | float) or isinstance(value, bool):
        return False
    if not isinstance(lo, int | float) or not isinstance(hi, int | float):
        return False
    return (value > lo if lo_open else value >= lo) and (value < hi if hi_open else value <= hi)


_ENV: dict[str, Any] = {
    "_get": _get,
    "_M": _MISSING,
    "_lt": _order("<"),
    "_le": _order("<="),
    "_gt": _order(">"),
    "_ge": _order(">="),
    "_eq": _eq,
    "_ne": _ne,
    "_in": _in,
    "_range": _in_range,
    "_add": _arith("+"),
    "_sub": _arith("-"),
    "_mul": _arith("*"),
    "_div": _arith("/"),
}
_CMP = {"<": "_lt", "<=": "_le", ">": "_gt", ">=": "_ge", "=": "_eq", "!=": "_ne"}
_ARITH = {"+": "_add", "-": "_sub", "*": "_mul", "/": "_div"}


@dataclass(slots=True)
class _Ctx:
    prop: L.Property
    topic: str
    alias: str | None  # the alias this event may refer to
    alias_topics: tuple[str, ...]  # the topics that alias binds
    consts: list[Any]
    bound_fields: set[tuple[str, ...]]
    own_fields: set[tuple[str, ...]]


def _err(ctx: _Ctx, pos: L.Pos, why: str) -> PropertyError:
    return PropertyError(f"{ctx.prop.source}:{pos.line}:{pos.column}: {why}")


def _value(e: L.Expr, ctx: _Ctx) -> str:
    if isinstance(e, L.Const):
        ctx.consts.append(e.value)
        return f"_c[{len(ctx.consts) - 1}]"
    if isinstance(e, L.Ref):
        if e.alias is None:
            why = topics.check_field(ctx.topic, e.path)
            if why is not None:
                raise _err(ctx, e.pos, why)
            ctx.own_fields.add(e.path)
            if len(e.path) == 1 and e.path[0] not in topics.LAZY_FIELDS:
                return f"r.get({e.path[0]!r}, _M)"
            return f"_get(r, {e.path!r})"
        if e.alias != ctx.alias:
            known = f"; this event can refer to @{ctx.alias}" if ctx.alias else ""
            raise _err(ctx, e.pos, f"alias @{e.alias} is not bound before this event{known}")
        for topic in ctx.alias_topics:
            why = topics.check_field(topic, e.path)
            if why is not None:
                raise _err(ctx, e.pos, f"@{e.alias}: {why}")
        ctx.bound_fields.add(e.path)
        return f"_get(b, {e.path!r})"
    if isinstance(e, L.Arith):
        return f"{_ARITH[e.op]}({_value(e.left, ctx)}, {_value(e.right, ctx)})"
    return f"(True if ({_bool(e, ctx)}) else False)"


def _direct_equality(e: L.Compare, ctx: _Ctx) -> str | None:
    """``field = "text"`` (or ``!=``) as a plain comparison, the common case made fast.

    A string equals only an equal string, so ``==`` against a string constant means the
    same as :func:`_eq` (a missing value, ``_M``, equals nothing).
    """
    if e.op not in ("=", "!=") or not isinstance(e.right, L.Const):
        return None
    if not isinstance(e.right.value, str) or not isinstance(e.left, L.Ref):
        return None
    left = _value(e.left, ctx)
    const = _value(e.right, ctx)
    if e.op == "=":
        return f"({left} == {const})"
    return f"((_x := {left}) is not _M and _x != {const})"


def _bool(e: L.Expr, ctx: _Ctx) -> str:
    if isinstance(e, L.Logic):
        return "(" + f" {e.op} ".join(_bool(i, ctx) for i in e.items) + ")"
    if isinstance(e, L.Not):
        return f"(not {_bool(e.item, ctx)})"
    if isinstance(e, L.Compare):
        fast = _direct_equality(e, ctx)
        if fast is not None:
            return fast
        return f"{_CMP[e.op]}({_value(e.left, ctx)}, {_value(e.right, ctx)})"
    if isinstance(e, L.InSet):
        items = ", ".join(_value(i, ctx) for i in e.items)
        test = f"_in({_value(e.value, ctx)}, ({items},))"
        return f"(not {test})" if e.negated else test
    if isinstance(e, L.InRange):
        test = (
            f"_range({_value(e.value, ctx)}, {_value(e.lo, ctx)}, {_value(e.hi, ctx)}, "
            f"{e.lo_open}, {e.hi_open})"
        )
        return f"(not {test})" if e.negated else test
    if isinstance(e, L.Ref):
        return f"({_value(e, ctx)} is True)"
    if isinstance(e, L.Const):
        return "True" if e.value is True else "False"
    return f"({_value(e, ctx)} is True)"


@dataclass(frozen=True, slots=True)
class Matcher:
    """One alternative of an event: its canonical topic and its compiled predicate."""

    topic: str
    pred: Pred | None  # None: every event of the topic
    uses_bound: bool  # the predicate reads the bound alias
    bound_fields: frozenset[tuple[str, ...]]  # the fields of the bound event it reads
    own_fields: frozenset[tuple[str, ...]]  # the fields of its own event it reads
    #: ``(field, "text")`` when the predicate requires ``field = "text"`` (a top-level
    #: conjunct): the checker hands the monitor only events with that value.
    key: tuple[str, str] | None = None


def compile_events(
    prop: L.Property,
    events: L.Events,
    *,
    alias: str | None = None,
    alias_topics: tuple[str, ...] = (),
) -> tuple[Matcher, ...]:
    """The matchers of ``events``; ``alias`` is the one alias its predicates may read."""
    out: list[Matcher] = []
    for ev in events.alternatives:
        topic = topics.canonical(ev.topic)
        if topic is None:
            raise PropertyError(
                f"{prop.source}:{ev.pos.line}:{ev.pos.column}: unknown topic {ev.topic!r}"
                f"{topics.suggest(ev.topic, topics.TOPICS)}"
            )
        if ev.alias is not None and len(events.alternatives) > 1:
            raise PropertyError(
                f"{prop.source}:{ev.pos.line}:{ev.pos.column}: an alias names one event, "
                "not one of a disjunction"
            )
        if ev.pred is None:
            out.append(Matcher(topic, None, False, frozenset(), frozenset()))
            continue
        ctx = _Ctx(prop, topic, alias, alias_topics, [], set(), set())
        src = f"def pred(r, b):\n    return {_bool(ev.pred, ctx)}\n"
        env = dict(_ENV, _c=tuple(ctx.consts))
        exec(compile(src, f"<property {prop.name}>", "exec"), env)
        out.append(
            Matcher(
                topic,
                env["pred"],
                bool(ctx.bound_fields),
                frozenset(ctx.bound_fields),
                frozenset(ctx.own_fields),
                _required(ev.pred),
            )
        )
    return tuple(out)


def _required(e: L.Expr) -> tuple[str, str] | None:
    """A ``field = "text"`` the predicate cannot be true without, if there is one."""
    items = e.items if isinstance(e, L.Logic) and e.op == "and" else (e,)
    for item in items:
        if (
            isinstance(item, L.Compare)
            and item.op == "="
            and isinstance(item.left, L.Ref)
            and item.left.alias is None
            and len(item.left.path) == 1
            and isinstance(item.right, L.Const)
            and isinstance(item.right.value, str)
        ):
            return item.left.path[0], item.right.value
    return None


def referenced_fields(prop: L.Property) -> set[tuple[str, str]]:
    """``(topic, top-level field)`` pairs the property reads, bound aliases included."""
    out: set[tuple[str, str]] = set()

    def walk(e: L.Expr | None, topic: str, alias_topics: tuple[str, ...]) -> None:
        if e is None or isinstance(e, L.Const):
            return
        if isinstance(e, L.Ref):
            for t in (topic,) if e.alias is None else alias_topics:
                out.add((t, e.path[0]))
        elif isinstance(e, L.Arith | L.Compare):
            walk(e.left, topic, alias_topics)
            walk(e.right, topic, alias_topics)
        elif isinstance(e, L.InSet):
            for i in (e.value, *e.items):
                walk(i, topic, alias_topics)
        elif isinstance(e, L.InRange):
            for i in (e.value, e.lo, e.hi):
                walk(i, topic, alias_topics)
        elif isinstance(e, L.Logic):
            for i in e.items:
                walk(i, topic, alias_topics)
        else:
            walk(e.item, topic, alias_topics)

    groups = [prop.scope.activator, prop.scope.terminator, prop.pattern.first, prop.pattern.second]
    all_topics = {
        topics.canonical(ev.topic) or ev.topic
        for g in groups
        if g is not None
        for ev in g.alternatives
    }
    for g in groups:
        if g is None:
            continue
        for ev in g.alternatives:
            topic = topics.canonical(ev.topic) or ev.topic
            walk(ev.pred, topic, tuple(sorted(all_topics)))
    return out
