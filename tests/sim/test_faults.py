"""Declared ranges and faults in scenarios: loaded, checked, injected only when chosen."""

from __future__ import annotations

import pytest

from yamabico.errors import ScenarioError
from yamabico.kernel import Choice
from yamabico.kernel.choice import ScheduleChooser
from yamabico.sim.build import build
from yamabico.sim.builtins import load
from yamabico.sim.scenario import load_text
from yamabico.trace.events import Event, Fault
from yamabico.trace.sink import ListSink

RELAY = load("relay").text


def _events(text: str, chooser: object | None = None, until_us: int = 2_000_000) -> list[Event]:
    sink = ListSink()
    run = build(load_text(text, "t.toml"), 0, sink=sink, chooser=chooser)  # type: ignore[arg-type]
    run.machine.run(until_us)
    return sink.events


def test_ranges_and_faults_load() -> None:
    text = RELAY + (
        "\n[links.brain-io]\nper_msg_us = [400, 600]\n"
        "[faults.processes.LOCAL]\nsvc = 3\np = 0.5\n"
        "[faults.pus.io]\nhalt_s = 1.5\n"
        "[faults.pools.brain]\npool_bytes = 64\np = 0.1\n"
        "[faults.links.brain-io]\nstall_us = 9000\np = 0.2\n"
    )
    s = load_text(text, "t.toml")
    assert (s.links["brain-io"].per_msg_us, s.links["brain-io"].per_msg_max_us) == (400, 600)
    assert s.faults.process_faults == {"LOCAL": (3, 0.5)}
    assert s.faults.pu_halts == {"io": (1_500_000, 0.0)}
    assert s.faults.small_pools == {"brain": (64, 0.1)}
    assert s.faults.link_stalls == {"brain-io": (9000, 0.2)}
    assert s.faults.any


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        ("[links.brain-io]\nper_msg_us = [600, 400]\n", "t.toml:11: links.brain-io.per_msg_us"),
        ("[faults.processes.LOCAL]\nsvc = 0\n", "t.toml:11: faults.processes.LOCAL.svc"),
        ("[faults.processes.NOBODY]\nsvc = 3\n", "faults.processes.NOBODY: unknown key"),
        ("[faults.pus.io]\nhalt_s = 1\np = 1.5\n", "a probability must be 0..1"),
        ("[faults.links.brain-io]\np = 0.5\n", "missing stall_us"),
        ("[faults]\nsonr = 1\n", "did you mean 'sonar'?"),
        ("[explore]\nschedule = [[3, 1], [2, 1]]\n", "positions must increase"),
    ],
)
def test_bad_declarations_name_the_file_line_and_key(extra: str, message: str) -> None:
    with pytest.raises(ScenarioError, match=message.replace(".", r"\.").replace("?", r"\?")):
        load_text(RELAY + "\n" + extra, "t.toml")


def test_declared_faults_change_nothing_in_a_plain_run() -> None:
    declared = RELAY + (
        "\n[links.brain-io]\nper_msg_us = [500, 900]\n"
        "[faults.processes.LOCAL]\nsvc = 3\np = 1.0\n[faults.pus.io]\nhalt_s = 0.5\np = 1.0\n"
    )
    assert _events(declared) == _events(RELAY)


class _All:
    """Takes option 1 of every fault: injects everything that is declared."""

    def choose(self, choice: Choice) -> int:
        return 1 if choice.kind == "fault" else 0


def test_a_chosen_fault_is_injected() -> None:
    text = RELAY + "\n[faults.processes.LOCAL]\nsvc = 3\n[faults.pus.io]\nhalt_s = 0.5\n"
    faults = [e for e in _events(text, _All()) if type(e) is Fault]
    assert [(f.pu, f.pid) for f in faults] == [("io", 1), ("brain", 2)]
    assert faults[0].t == 500_000
    assert faults[0].error == "injected fault: PU io halted"
    assert faults[1].error == "InjectedFault: injected fault at its SVC number 3"


def test_a_smaller_pool_and_a_stall_are_injected() -> None:
    text = RELAY + "\n[faults.pools.io]\npool_bytes = 0\n"
    assert _events(text, _All()) != _events(text)
    stall = RELAY + "\n[faults.links.brain-io]\nstall_us = 100000\n"
    assert _events(stall, _All()) != _events(stall)


def test_a_schedule_in_the_scenario_is_replayed() -> None:
    text = RELAY + "\n[faults.processes.LOCAL]\nsvc = 3\n"
    labels: list[str] = []

    class Note:
        def choose(self, choice: Choice) -> int:
            labels.append(choice.label)
            return 0

    _events(text, Note())
    at = labels.index("process LOCAL svc 3")
    replayed = _events(text + f"\n[explore]\nschedule = [[{at}, 1]]\n")
    assert replayed == _events(text, ScheduleChooser(((at, 1),)))
    assert [e.pid for e in replayed if type(e) is Fault] == [2]
