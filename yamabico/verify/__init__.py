"""The offline verifier: audit a recorded trace against the paper's rules.

It reads only the trace (``yamabico.trace``), never the kernel or the simulator,
so it catches the kernel's own bugs and audits logs this kernel did not write::

    from yamabico.verify import verify
    report = verify(events)          # any iterable of trace events
    assert report.ok, report.failed
"""

from __future__ import annotations

from yamabico.verify.api import verify, verify_log
from yamabico.verify.checker import Checker
from yamabico.verify.graph import build_graph, write_graph
from yamabico.verify.invariants import IDS, UnknownInvariantError
from yamabico.verify.report import (
    Entry,
    InvariantResult,
    Report,
    Unreadable,
    Violation,
    to_json_obj,
    to_junit,
)

__all__ = [
    "IDS",
    "Checker",
    "Entry",
    "InvariantResult",
    "Report",
    "UnknownInvariantError",
    "Unreadable",
    "Violation",
    "build_graph",
    "to_json_obj",
    "to_junit",
    "verify",
    "verify_log",
    "write_graph",
]
