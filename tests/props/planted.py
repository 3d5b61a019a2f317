"""Run the paper's programs with a planted bug, and check properties over the run.

A bug is a wrapper around one of the paper's programs (``yamabico/programs``):
``on_svc`` may replace each SVC the program yields by a list of SVCs (the
program gets the result of the last one), ``on_message`` may hide a message the
program would have received (it then waits again).
"""

from __future__ import annotations

from collections.abc import Callable, Generator
from typing import Any

import msgspec
import pytest

from yamabico.kernel import SVC, Context, Message, Program, Wait
from yamabico.props import PropsChecker
from yamabico.props import Report as PropsReport
from yamabico.sim import build as sim_build
from yamabico.sim.builtins import resolve
from yamabico.sim.scenario import load_text
from yamabico.trace.events import Event

OnSvc = Callable[[Context, SVC], list[SVC]]
OnMessage = Callable[[Context, Message], bool]  # True: the program receives it


def tampered(
    inner: Program, on_svc: OnSvc | None = None, on_message: OnMessage | None = None
) -> Program:
    """``inner`` with a bug planted by ``on_svc`` / ``on_message``."""

    def program(ctx: Context) -> Generator[SVC, Any, None]:
        gen = inner(ctx)
        try:
            svc = next(gen)
            while True:
                result: Any = None
                for s in on_svc(ctx, svc) if on_svc is not None else [svc]:
                    result = yield s
                while (
                    on_message is not None
                    and isinstance(svc, Wait)
                    and isinstance(result, Message)
                    and not on_message(ctx, result)
                ):
                    result = yield svc
                svc = gen.send(result)
        except StopIteration:
            return

    return program


class Both:
    """A sink and an observer at once: kernel events and samples, in emission order."""

    def __init__(self, checker: PropsChecker) -> None:
        self.checker = checker
        self.records: list[Event | tuple[str, int, Any]] = []

    def emit(self, event: Event) -> None:
        self.checker.event(event)
        self.records.append(event)

    def sample(self, topic: str, t_us: int, obj: msgspec.Struct) -> None:
        self.checker.sample(topic, t_us, obj)
        self.records.append((topic, t_us, obj))


def run(
    monkeypatch: pytest.MonkeyPatch,
    scenario: str,
    props: Any,
    *,
    bugs: dict[str, Program] | None = None,
    duration_s: float | None = None,
) -> PropsReport:
    """Run ``scenario`` (a built-in name or TOML text), the named programs replaced by
    ``bugs``, checking ``props`` online; the report."""
    from yamabico.props import properties

    for name, program in (bugs or {}).items():
        pu, pid, _old, children, servers = sim_build.ROBOT[name]
        monkeypatch.setitem(sim_build.ROBOT, name, (pu, pid, program, children, servers))
    sc = load_text(scenario, "test.toml") if "\n" in scenario else resolve(scenario)
    checker = PropsChecker(properties(props))
    both = Both(checker)
    r = sim_build.build(sc, 0, sink=both, observer=both)
    r.machine.run(sc.duration_us if duration_s is None else round(duration_s * 1e6))
    return checker.report()
