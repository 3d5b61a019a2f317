"""User properties beside the 15 invariants in ``yamabico verify``: one read of the log
feeds both the verifier and the properties' monitors, and their verdicts share the
table, the JSON (``"kind": "property"`` entries in ``invariants``) and the JUnit XML."""

from __future__ import annotations

import difflib
import gc
import os
import xml.etree.ElementTree as ET
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

from yamabico.errors import YamabicoError
from yamabico.props import Property, PropsChecker, Witness, load, validate
from yamabico.props import Report as PropsReport
from yamabico.props.scenario import from_scenario
from yamabico.trace.events import Event
from yamabico.trace.reader import open_log
from yamabico.verify import Checker, Report
from yamabico.verify.api import PROGRESS_EVERY
from yamabico.verify.invariants import IDS, parse_only


def load_files(files: Sequence[Path]) -> list[Property]:
    """The properties of every ``--props`` file, in order; a name may appear once."""
    props: list[Property] = []
    for f in files:
        props.extend(load(f))
    return validate(props)


def split_only(
    only: str | None, prop_names: Iterable[str]
) -> tuple[frozenset[str] | None, frozenset[str] | None]:
    """``--only``'s invariant ids and property names; an unknown name is an error."""
    if only is None:
        return None, None
    names = set(prop_names)
    wanted = [w.strip() for w in only.split(",") if w.strip()]
    props = frozenset(w for w in wanted if w in names and w not in IDS)
    rest = [w for w in wanted if w not in props]
    for w in rest:
        if w not in IDS:
            close = difflib.get_close_matches(w, [*IDS, *sorted(names)], n=1, cutoff=0.0)
            hint = f"; did you mean '{close[0]}'?" if close else ""
            raise YamabicoError(f"unknown invariant or property '{w}'{hint}")
    invariants = parse_only(rest) if rest else frozenset()
    return invariants, props


def audit(
    path: str | os.PathLike[str],
    props: Sequence[Property],
    *,
    log_props: bool,
    window_ms: int = 1000,
    only: str | None = None,
    on_progress: Callable[[int], None] | None = None,
) -> tuple[Report, PropsReport]:
    """Audit a log against the invariants and ``props`` (and its own, if ``log_props``)
    in one read. ``props`` given on the command line replace a log's property of the
    same name."""
    log = open_log(path)
    with log:
        own = from_scenario(log.scenario_text, f"{os.fspath(path)} (scenario)") if log_props else []
        given = {p.name for p in props}
        every = [*props, *(p for p in own if p.name not in given)]
        inv_only, prop_only = split_only(only, [p.name for p in every])
        if prop_only is not None:
            every = [p for p in every if p.name in prop_only]
        checker = Checker(window_ms=window_ms)
        pc = PropsChecker(every)
        # The monitors make a dict per event they read, none in a cycle: with the cyclic
        # collector on, its collections would walk the verifier's state again and again
        # (as yamabico/replay/collector.py explains for the replay).
        enabled = gc.isenabled()
        gc.disable()
        try:
            count = 0
            for batch in log.record_batches(pc.sim_topics):
                pc.feed(batch)
                events = [r for r in batch if type(r) is not tuple] if pc.sim_topics else batch
                checker.feed(events)  # type: ignore[arg-type]
                if on_progress is not None:
                    before, count = count, count + len(events)
                    if count // PROGRESS_EVERY != before // PROGRESS_EVERY:
                        on_progress(count)
            if on_progress is not None:
                on_progress(count)
        finally:
            if enabled:
                gc.enable()
        problem = None if log.complete else log.problem
    report = checker.report(problem=problem, only=inv_only)
    if not report.complete and report.problem is None:
        report.problem = "the log does not end with run_end"
    report.path = os.fspath(path)
    preport = pc.report(complete=report.complete, problem=report.problem)
    preport.path = report.path
    return report, preport


def has_log_props(path: str | os.PathLike[str]) -> bool:
    """Whether a log's scenario carries ``[[properties]]`` (reads only the log's head)."""
    with open_log(path) as log:
        return bool(from_scenario(log.scenario_text, f"{os.fspath(path)} (scenario)"))


def to_json(report: Report, props: PropsReport) -> dict[str, Any]:
    """One entry of ``logs``: the invariants' and then the properties' results."""
    out = report.to_dict()
    out["invariants"] = [{"kind": "invariant", **r} for r in out["invariants"]] + [
        r.to_dict() for r in props.results
    ]
    out["ok"] = report.ok and props.ok
    return out


def add_junit(xml: bytes, props: Sequence[PropsReport]) -> bytes:
    """Add one test case per property to each log's test suite of ``to_junit``'s XML."""
    root = ET.fromstring(xml)
    by_name = {s.get("name"): s for s in root.iter("testsuite")}
    total = int(root.get("tests", "0"))
    failures = int(root.get("failures", "0"))
    for rep in props:
        suite = by_name.get(rep.path)
        if suite is None:
            continue
        failed = 0
        for r in rep.results:
            case = ET.SubElement(suite, "testcase", classname=rep.path, name=r.id)
            if r.ok:
                if r.vacuous:
                    ET.SubElement(case, "system-out").text = "vacuous: nothing triggered it"
                continue
            failed += 1
            first = r.violations[0] if r.violations else None
            head = f"{r.count} violation(s)" + (f"; first: {first}" if first else "")
            failure = ET.SubElement(case, "failure", message=head, type="property")
            lines = [str(v) for v in r.violations]
            if r.count > len(r.violations):
                lines.append(f"... and {r.count - len(r.violations)} more")
            failure.text = "\n".join(lines)
        suite.set("tests", str(int(suite.get("tests", "0")) + len(rep.results)))
        suite.set("failures", str(int(suite.get("failures", "0")) + failed))
        total += len(rep.results)
        failures += failed
    root.set("tests", str(total))
    root.set("failures", str(failures))
    ET.indent(root)
    out: bytes = ET.tostring(root, encoding="utf-8", xml_declaration=True)
    return out + b"\n"


class Online:
    """Properties checked while ``yamabico record`` runs (a :class:`~yamabico.sim.recording.Watch`).

    With ``stop_on_violation`` the first violation stops the machine: its ``run_end``
    reason is ``"property"``.
    """

    def __init__(self, props: Sequence[Property], *, stop_on_violation: bool) -> None:
        self.checker = PropsChecker(props, on_violation=self._violated)
        self.stop_on_violation = stop_on_violation
        self.first: Witness | None = None
        self._stop: Callable[[str], None] | None = None

    def event(self, event: Event) -> None:
        """One kernel event."""
        self.checker.event(event)

    def sample(self, topic: str, t_us: int, obj: Any) -> None:
        """One simulator sample."""
        self.checker.sample(topic, t_us, obj)

    def attach(self, stop: Callable[[str], None]) -> None:
        """The machine's ``stop``."""
        self._stop = stop

    def _violated(self, w: Witness) -> None:
        if self.first is None:
            self.first = w
            if self.stop_on_violation and self._stop is not None:
                self._stop("property")

    def report(self) -> PropsReport:
        """The verdicts at the end of the run."""
        return self.checker.report()
