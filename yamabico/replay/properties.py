"""User properties in the replay: violations beside the invariants', a track per property.

Each stored violation of a property (``docs/properties.md``) becomes a row of
``/verify/violations`` at its trigger's ``seq`` and ``t``, with the same marker on
the map as an invariant's (``[name] pu/pid: sentence``). ``/props/<name>`` is the
property's pass/fail track (a state lane): ``pass`` (or ``vacuous``) from the start,
``FAIL`` from the moment of its first violation (``at_t``: the deadline missed, the
scope's end). ``/verify/properties`` is a static table of the verdicts.
"""

from __future__ import annotations

from typing import Final

import numpy as np
import rerun as rr

from yamabico.props import Report as PropsReport
from yamabico.replay.columns import Recorder
from yamabico.replay.violations import ENTITY, Locate, finding_columns

TRACKS: Final = "/props"
SUMMARY_ENTITY: Final = "/verify/properties"
PASS_COLOR: Final = 0x3FB950FF
FAIL_COLOR: Final = 0xF85149FF
VACUOUS_COLOR: Final = 0x6E7681FF


def track(name: str) -> str:
    """The entity of one property's pass/fail track."""
    safe = "".join(c if c.isalnum() or c in "-_" else "_" for c in name)
    return f"{TRACKS}/{safe}"


def log_properties(recorder: Recorder, report: PropsReport, locate: Locate, t0: int = 0) -> int:
    """Send the properties' violations, tracks and summary; returns the rows sent."""
    if not report.results:
        return 0
    _summary(recorder, report)
    rows = sorted(
        ((w, r.id) for r in report.results for w in r.violations), key=lambda x: (x[0].seq, x[1])
    )
    for r in report.results:
        first = r.violations[0] if r.violations else None
        state = "vacuous" if r.vacuous else "pass"
        t_us, seq, states = [t0], [0], [state]
        if first is not None:
            t_us.append(max(first.at_t, t0))
            seq.append(first.seq)
            states.append("FAIL")
        recorder.send(track(r.id), t_us, seq, list(rr.StateChange.columns(state=states)))
        recorder.log_static(
            track(r.id),
            rr.StateConfiguration(
                values=["pass", "vacuous", "FAIL"],
                colors=np.asarray([PASS_COLOR, VACUOUS_COLOR, FAIL_COLOR], dtype=np.uint32),
            ),
        )
    if not rows:
        return 0
    texts = [f"[{name}] {w.trigger.pu}{'' if w.trigger.pid is None else f'/{w.trigger.pid}'}: "
             f"{w.message}" for w, name in rows]  # fmt: skip
    columns = finding_columns(texts, [(w.t, name) for w, name in rows], locate)
    recorder.send(ENTITY, [w.t for w, _ in rows], [w.seq for w, _ in rows], columns)
    return len(rows)


def _summary(recorder: Recorder, report: PropsReport) -> None:
    lines = ["| property | verdict | violations | first at seq |", "|---|---|---|---|"]
    for r in report.results:
        first = str(r.violations[0].seq) if r.violations else ""
        lines.append(f"| {r.id} | {r.verdict} | {r.count} | {first} |")
    head = "**every property holds**" if report.ok else f"**failed: {', '.join(report.failed)}**"
    recorder.log_static(
        SUMMARY_ENTITY,
        rr.TextDocument(head + "\n\n" + "\n".join(lines), media_type=rr.MediaType.MARKDOWN),
    )
