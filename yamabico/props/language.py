"""The property language's syntax tree: a scope, a pattern, events and predicates.

The shape is HPL's (the High-level Property Specification Language of HAROS,
``docs/properties.md``): ``scope: pattern``, where each event is a topic, an
optional alias and an optional predicate in braces. The tree is plain frozen
dataclasses; :mod:`yamabico.props.parser` builds it and
:mod:`yamabico.props.compiler` turns it into monitors.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final, TypeAlias

#: Scope kinds.
GLOBALLY: Final = "globally"
AFTER: Final = "after"
UNTIL: Final = "until"
AFTER_UNTIL: Final = "after-until"

#: Pattern kinds, by the word that introduces them.
ABSENCE: Final = "absence"  # no E
EXISTENCE: Final = "existence"  # some E
BOUNDED: Final = "bounded-existence"  # at most N E within T
RESPONSE: Final = "response"  # A causes B
PRECEDENCE: Final = "precedence"  # B requires A
PREVENTION: Final = "prevention"  # A forbids B

Scalar: TypeAlias = int | float | str | bool


@dataclass(frozen=True, slots=True)
class Pos:
    """Where a piece of text starts: 1-based line and column."""

    line: int
    column: int


@dataclass(frozen=True, slots=True)
class Const:
    """A literal number, string or boolean."""

    value: Scalar


@dataclass(frozen=True, slots=True)
class Ref:
    """A field of the event (``alias`` None) or of an aliased earlier event (``@R.field``)."""

    path: tuple[str, ...]
    alias: str | None
    pos: Pos

    @property
    def field(self) -> str:
        """The dotted field name."""
        return ".".join(self.path)


@dataclass(frozen=True, slots=True)
class Arith:
    """``left op right`` with op one of ``+ - * /``; ``-x`` is ``0 - x``."""

    op: str
    left: Expr
    right: Expr


@dataclass(frozen=True, slots=True)
class Compare:
    """``left op right`` with op one of ``= != < <= > >=``."""

    op: str
    left: Expr
    right: Expr


@dataclass(frozen=True, slots=True)
class InSet:
    """``value in {a, b, ...}`` (``negated``: ``not in``)."""

    value: Expr
    items: tuple[Expr, ...]
    negated: bool


@dataclass(frozen=True, slots=True)
class InRange:
    """``value in [lo to hi]``; ``![`` and ``]!`` exclude the bound, as in HPL."""

    value: Expr
    lo: Expr
    hi: Expr
    lo_open: bool
    hi_open: bool
    negated: bool


@dataclass(frozen=True, slots=True)
class Logic:
    """``and`` / ``or`` of two or more operands."""

    op: str
    items: tuple[Expr, ...]


@dataclass(frozen=True, slots=True)
class Not:
    """``not operand``."""

    item: Expr


Expr: TypeAlias = Const | Ref | Arith | Compare | InSet | InRange | Logic | Not


@dataclass(frozen=True, slots=True)
class Event:
    """One event: a topic, an optional alias that binds it, an optional predicate."""

    topic: str
    alias: str | None
    pred: Expr | None
    text: str  # as written, for messages
    pos: Pos


@dataclass(frozen=True, slots=True)
class Events:
    """An event, or HPL's disjunction ``(E1 or E2 ...)`` of events."""

    alternatives: tuple[Event, ...]
    text: str

    @property
    def alias(self) -> str | None:
        """The alias of a single event (a disjunction binds none)."""
        return self.alternatives[0].alias if len(self.alternatives) == 1 else None


@dataclass(frozen=True, slots=True)
class Scope:
    """``globally``, ``after P``, ``until Q`` or ``after P until Q``."""

    kind: str
    activator: Events | None = None
    terminator: Events | None = None


@dataclass(frozen=True, slots=True)
class Pattern:
    """What must hold in the scope. ``first`` and ``second`` are in the order written."""

    kind: str
    first: Events
    second: Events | None = None
    within_us: int | None = None
    bound: int | None = None  # N of ``at most N``


@dataclass(frozen=True, slots=True)
class Property:
    """A named property: ``scope: pattern``, with where it was written."""

    name: str
    text: str
    scope: Scope
    pattern: Pattern
    description: str = ""
    source: str = "<text>"
    pos: Pos = Pos(1, 1)

    @property
    def where(self) -> str:
        """``file:line:column`` of the property."""
        return f"{self.source}:{self.pos.line}:{self.pos.column}"
