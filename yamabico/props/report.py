"""What checking properties found: a verdict per property, with witnesses.

A result has the shape of an invariant's in ``yamabico verify --json`` (``id``,
``ok``, ``count``, ``violations``, ``details``) plus ``"kind": "property"``, the
property's ``text``, and ``vacuous``: true when the property passed only because
what would trigger it never happened (``docs/properties.md``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Final

#: Violations stored per property; more are counted, not kept.
MAX_STORED: Final = 100


@dataclass(slots=True, unsafe_hash=True)
class Point:
    """Where an event is in the log: its ``seq``, time [us], PU and pid (None: no process).

    Treat it as immutable (it is hashed). It is not a frozen dataclass because one is
    made for every event a property reads, and a frozen one takes three times as long
    to make (1.5 us against 0.4 us: a fifth of checking the WALW properties).
    """

    seq: int
    t: int
    pu: str
    pid: int | None

    def to_dict(self) -> dict[str, Any]:
        """As JSON."""
        return {"seq": self.seq, "t": self.t, "pu": self.pu, "pid": self.pid}

    def __str__(self) -> str:
        who = self.pu if self.pid is None else f"{self.pu}/{self.pid}"
        return f"seq {self.seq} t={self.t} us {who}"


@dataclass(frozen=True, slots=True)
class Witness:
    """One violation of a property: the event that triggered it and what made it one.

    ``trigger`` is the event the pattern is about (the request left unanswered, the
    forbidden event, the event with no required predecessor, the scope's start for an
    existence); ``deadline`` the time [us] that passed, if a deadline did; ``scope``
    the event that closed the scope, if that is what made it a violation; ``bound``
    the events bound by aliases (``{"alias": ..., **point}``); ``at`` where it became
    known (the deadline, the scope's end, ``run_end``).
    """

    name: str  # the property's
    trigger: Point
    message: str
    at_t: int
    deadline: int | None = None
    scope: Point | None = None
    bound: tuple[tuple[str, Point], ...] = ()

    @property
    def seq(self) -> int:
        """The trigger's ``seq``."""
        return self.trigger.seq

    @property
    def t(self) -> int:
        """The trigger's time [us]."""
        return self.trigger.t

    def to_dict(self) -> dict[str, Any]:
        """As JSON: the trigger's point first (the shape of an invariant's violation)."""
        return {
            **self.trigger.to_dict(),
            "message": self.message,
            "property": self.name,
            "at_t": self.at_t,
            "deadline": self.deadline,
            "scope": None if self.scope is None else self.scope.to_dict(),
            "bound": [{"alias": a, **p.to_dict()} for a, p in self.bound],
        }

    def __str__(self) -> str:
        return f"{self.trigger}: {self.message}"


@dataclass(slots=True)
class PropertyResult:
    """The verdict on one property."""

    id: str
    text: str
    description: str = ""
    where: str = ""
    violations: list[Witness] = field(default_factory=list)
    count: int = 0
    vacuous: bool = False
    pending: int = 0  # obligations still open when the log ended (not violations)
    details: dict[str, Any] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """True when the property holds on the log (vacuously or not)."""
        return self.count == 0

    @property
    def verdict(self) -> str:
        """``pass``, ``vacuous`` or ``FAIL``."""
        return "FAIL" if self.count else ("vacuous" if self.vacuous else "pass")

    def to_dict(self) -> dict[str, Any]:
        """As one entry of the ``invariants`` list of ``yamabico verify --json``."""
        return {
            "id": self.id,
            "kind": "property",
            "ok": self.ok,
            "vacuous": self.vacuous,
            "count": self.count,
            "violations": [v.to_dict() for v in self.violations],
            "details": {
                "text": self.text,
                "description": self.description,
                "where": self.where,
                "pending": self.pending,
                **self.details,
            },
        }


@dataclass(slots=True)
class Report:
    """Properties checked over one log or one in-memory trace."""

    results: list[PropertyResult]
    events: int
    complete: bool
    problem: str | None = None
    path: str = "<events>"

    @property
    def ok(self) -> bool:
        """True when every property holds."""
        return all(r.ok for r in self.results)

    @property
    def failed(self) -> list[str]:
        """The names of the properties that failed."""
        return [r.id for r in self.results if not r.ok]

    def result(self, name: str) -> PropertyResult:
        """The result of one property; KeyError if there is none."""
        for r in self.results:
            if r.id == name:
                return r
        raise KeyError(name)

    def to_dict(self) -> dict[str, Any]:
        """As JSON."""
        return {
            "path": self.path,
            "ok": self.ok,
            "complete": self.complete,
            "problem": self.problem,
            "events": self.events,
            "properties": [r.to_dict() for r in self.results],
        }
