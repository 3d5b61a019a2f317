"""What an audit found: violations per invariant, as Python objects, JSON and JUnit XML."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Final

from yamabico.verify.invariants import SUMMARIES

#: Violations stored per invariant; more are counted, not kept.
MAX_STORED: Final = 100


@dataclass(frozen=True, slots=True)
class Violation:
    """One counterexample: the event where a rule broke, and a sentence saying how."""

    seq: int
    t: int  # virtual time [us]
    pu: str
    pid: int | None
    message: str

    def to_dict(self) -> dict[str, Any]:
        """The violation as the JSON report writes it."""
        return {
            "seq": self.seq,
            "t": self.t,
            "pu": self.pu,
            "pid": self.pid,
            "message": self.message,
        }

    def __str__(self) -> str:
        who = self.pu if self.pid is None else f"{self.pu}/{self.pid}"
        return f"seq {self.seq} t={self.t} us {who}: {self.message}"


@dataclass(slots=True)
class InvariantResult:
    """The verdict on one invariant: its stored violations and how many there were."""

    id: str
    violations: list[Violation] = field(default_factory=list)
    count: int = 0  # all violations found, stored or not
    details: dict[str, Any] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """True when the invariant holds."""
        return self.count == 0

    @property
    def summary(self) -> str:
        """What holds when this invariant passes."""
        return SUMMARIES[self.id]

    def to_dict(self) -> dict[str, Any]:
        """The result as the JSON report writes it."""
        return {
            "id": self.id,
            "ok": self.ok,
            "count": self.count,
            "violations": [v.to_dict() for v in self.violations],
            "details": self.details,
        }


@dataclass(slots=True)
class Report:
    """The audit of one log (or one in-memory trace)."""

    invariants: list[InvariantResult]
    events: int
    complete: bool
    problem: str | None = None  # why the log is incomplete
    path: str = "<events>"
    notes: list[str] = field(default_factory=list)  # what the reader worked around

    @property
    def ok(self) -> bool:
        """True when every reported invariant holds."""
        return all(r.ok for r in self.invariants)

    def result(self, invariant_id: str) -> InvariantResult:
        """The result of one invariant; KeyError if it was not reported."""
        for r in self.invariants:
            if r.id == invariant_id:
                return r
        raise KeyError(invariant_id)

    @property
    def failed(self) -> list[str]:
        """The ids of the invariants that failed, in report order."""
        return [r.id for r in self.invariants if not r.ok]

    def to_dict(self) -> dict[str, Any]:
        """The report as one entry of the JSON output's ``logs`` list."""
        return {
            "path": self.path,
            "ok": self.ok,
            "complete": self.complete,
            "problem": self.problem,
            "notes": self.notes,
            "events": self.events,
            "invariants": [r.to_dict() for r in self.invariants],
        }


@dataclass(frozen=True, slots=True)
class Unreadable:
    """A log that could not be audited at all (not a yamabico log, missing, ...)."""

    path: str
    error: str  # the one-line reason, as ``error: ...`` says it
    ok: bool = False

    def to_dict(self) -> dict[str, Any]:
        """The entry of the JSON output's ``logs`` list: path, ``ok: false``, error."""
        return {"path": self.path, "ok": False, "error": self.error}


#: One entry of a many-log audit: a report, or why there is none.
Entry = Report | Unreadable


def to_json_obj(reports: Sequence[Entry]) -> dict[str, Any]:
    """The one JSON object ``yamabico verify --json`` prints."""
    return {"ok": all(r.ok for r in reports), "logs": [r.to_dict() for r in reports]}


def to_junit(reports: Sequence[Entry]) -> bytes:
    """A JUnit XML document: one test suite per log, one test case per invariant.

    An unreadable log is a suite with one errored test case, ``readable``.
    """
    suites = ET.Element("testsuites", name="yamabico verify")
    total = failures = errors = 0
    for report in reports:
        if isinstance(report, Unreadable):
            suite = ET.SubElement(
                suites,
                "testsuite",
                name=report.path,
                tests="1",
                failures="0",
                errors="1",
                skipped="0",
            )
            case = ET.SubElement(suite, "testcase", classname=report.path, name="readable")
            error = ET.SubElement(case, "error", message=report.error, type="unreadable")
            error.text = report.error
            total += 1
            errors += 1
            continue
        failed = len(report.failed)
        suite = ET.SubElement(
            suites,
            "testsuite",
            name=report.path,
            tests=str(len(report.invariants)),
            failures=str(failed),
            errors="0",
            skipped="0",
        )
        props = ET.SubElement(suite, "properties")
        ET.SubElement(props, "property", name="events", value=str(report.events))
        ET.SubElement(props, "property", name="complete", value=str(report.complete).lower())
        for r in report.invariants:
            case = ET.SubElement(suite, "testcase", classname=report.path, name=r.id)
            if r.ok:
                continue
            first = r.violations[0] if r.violations else None
            head = f"{r.count} violation(s)" + (f"; first: {first}" if first else "")
            failure = ET.SubElement(case, "failure", message=head, type=r.id)
            lines = [str(v) for v in r.violations]
            if r.count > len(r.violations):
                lines.append(f"... and {r.count - len(r.violations)} more")
            failure.text = "\n".join(lines)
        total += len(report.invariants)
        failures += failed
    suites.set("tests", str(total))
    suites.set("failures", str(failures))
    suites.set("errors", str(errors))
    ET.indent(suites)
    xml: bytes = ET.tostring(suites, encoding="utf-8", xml_declaration=True)
    return xml + b"\n"
