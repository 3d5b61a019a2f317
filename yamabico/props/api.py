"""The entry points: load properties, check them over events or a log."""

from __future__ import annotations

import os
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from yamabico.props import language as L
from yamabico.props.checker import PropsChecker
from yamabico.props.monitors import Monitor
from yamabico.props.parser import PropertyError, parse
from yamabico.props.report import Report
from yamabico.trace.events import Event
from yamabico.trace.reader import open_log

PropsLike = str | os.PathLike[str] | L.Property | Sequence[L.Property | str | os.PathLike[str]]


def load(path: str | os.PathLike[str]) -> list[L.Property]:
    """The properties of a ``.props`` file, checked against the topics and fields."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        why = exc.strerror if isinstance(exc, OSError) else "it is not UTF-8 text"
        raise PropertyError(f"cannot read property file {p}: {why}") from None
    return validate(parse(text, os.fspath(p)))


def validate(props: Sequence[L.Property]) -> list[L.Property]:
    """Compile each property once (unknown topics and fields raise), and refuse a name
    given twice."""
    seen: dict[str, L.Property] = {}
    for prop in props:
        if prop.name in seen:
            raise PropertyError(
                f"{prop.where}: property {prop.name!r} is already defined at "
                f"{seen[prop.name].where}"
            )
        seen[prop.name] = prop
        Monitor(prop)
    return list(props)


def properties(props: PropsLike) -> list[L.Property]:
    """Properties from a file path, a property text, parsed properties or a list of those.

    A ``str`` that names an existing file is read as one; any other ``str`` is text.
    """
    items: Sequence[Any] = (
        [props] if isinstance(props, str | os.PathLike | L.Property) else list(props)
    )
    out: list[L.Property] = []
    for item in items:
        if isinstance(item, L.Property):
            out.append(item)
        elif isinstance(item, os.PathLike) or (isinstance(item, str) and os.path.isfile(item)):
            out.extend(load(item))
        else:
            out.extend(parse(str(item)))
    return validate(out)


def check(events_or_path: Iterable[Event] | str | os.PathLike[str], props: PropsLike) -> Report:
    """Check ``props`` over an iterable of events (or records) or a log file.

    Args:
        events_or_path: kernel events (and ``(topic, t_us, obj)`` samples) in log
            order, or the path of a recorded log (its ``/sim/*`` channels are read too).
        props: see :func:`properties`.
    """
    checker = PropsChecker(properties(props))
    if isinstance(events_or_path, str | os.PathLike):
        path = os.fspath(events_or_path)
        with open_log(path) as log:
            checker.feed(log.records(checker.sim_topics))
            complete, problem = log.complete, log.problem
        report = checker.report(complete=complete, problem=problem)
        report.path = path
        return report
    return checker.report_after(events_or_path)
