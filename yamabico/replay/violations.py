"""``/verify/violations``: the verifier's findings pinned to the moment they happened.

Each violation the report keeps becomes one row at its ``seq`` and ``t``: an
ERROR-level text line (``[invariant] pu/pid: sentence``) and, when the log has
robot poses, a marker on the map where the robot was at that moment (the same
entity holds both, so the map view shows the markers and the log view the
lines). The report keeps the first violations of each invariant
(``yamabico.verify.report.MAX_STORED``); a last line says how many more there were.
``/verify/summary`` is a static table of every invariant and its verdict.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Final

import numpy as np
import rerun as rr

from yamabico.replay.columns import Recorder
from yamabico.verify.report import Report, Violation

ENTITY: Final = "/verify/violations"
SUMMARY_ENTITY: Final = "/verify/summary"
MARKER_COLOR: Final = (248, 81, 73, 255)
MARKER_RADIUS_M: Final = 0.12

#: Where the robot was at a virtual time, or None when the log has no poses.
Locate = Callable[[int], "tuple[float, float] | None"]


def rows(report: Report) -> list[tuple[Violation, str, str]]:
    """``(violation, invariant id, text)`` of every stored violation, in ``seq`` order."""
    out: list[tuple[Violation, str, str]] = []
    for result in report.invariants:
        for v in result.violations:
            who = v.pu if v.pid is None else f"{v.pu}/{v.pid}"
            out.append((v, result.id, f"[{result.id}] {who}: {v.message}"))
        more = result.count - len(result.violations)
        if more > 0 and result.violations:
            last = result.violations[-1]
            text = f"[{result.id}] ... and {more} more violations not kept by the verifier"
            out.append((last, result.id, text))
    out.sort(key=lambda r: (r[0].seq, r[1]))
    return out


def finding_columns(texts: list[str], found: list[tuple[int, str]], locate: Locate) -> list[Any]:
    """The columns of findings on ``ENTITY``: a log line each, and a labelled map marker
    where the robot was at its ``t`` (none where ``locate`` knows no place)."""
    positions: list[tuple[float, float]] = []
    labels: list[str] = []
    lengths: list[int] = []
    for t, label in found:
        where = locate(t)
        if where is None:
            lengths.append(0)
        else:
            positions.append(where)
            labels.append(label)
            lengths.append(1)
    columns: list[Any] = list(rr.TextLog.columns(text=texts, level=["ERROR"] * len(texts)))
    if positions:
        n = len(positions)
        columns += list(
            rr.Points2D.columns(
                positions=np.asarray(positions, dtype=np.float32),
                radii=np.full(n, MARKER_RADIUS_M, dtype=np.float32),
                colors=np.tile(np.asarray(MARKER_COLOR, dtype=np.uint8), (n, 1)),
                labels=labels,
            ).partition(lengths)
        )
    return columns


def log_violations(recorder: Recorder, report: Report, locate: Locate) -> int:
    """Send the violations and the summary; returns how many rows were sent."""
    _log_summary(recorder, report)
    found = rows(report)
    if not found:
        return 0
    texts = [text for _, _, text in found]
    t_us = [v.t for v, _, _ in found]
    seq = [v.seq for v, _, _ in found]
    columns = finding_columns(texts, [(v.t, inv_id) for v, inv_id, _ in found], locate)
    recorder.send(ENTITY, t_us, seq, columns)
    return len(found)


def _log_summary(recorder: Recorder, report: Report) -> None:
    lines = [
        "| invariant | verdict | violations | first at seq |",
        "|---|---|---|---|",
    ]
    for r in report.invariants:
        first = str(r.violations[0].seq) if r.violations else ""
        lines.append(f"| {r.id} | {'ok' if r.ok else 'FAIL'} | {r.count} | {first} |")
    verdict = "every invariant holds" if report.ok else f"failed: {', '.join(report.failed)}"
    head = f"**{report.events} events, {'complete' if report.complete else 'incomplete'}: "
    head += f"{verdict}**"
    if report.problem:
        head += f"\n\n{report.problem}"
    recorder.log_static(
        SUMMARY_ENTITY,
        rr.TextDocument(head + "\n\n" + "\n".join(lines), media_type=rr.MediaType.MARKDOWN),
    )
