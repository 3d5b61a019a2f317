"""The fuzz scenario form: written and read back exactly, malformed text refused in one line."""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, given, settings

from yamabico.errors import ScenarioError
from yamabico.fuzz.ops import OpAlarm, OpFault, OpIo, OpSend, OpSleep, OpWait
from yamabico.fuzz.scenario import (
    FORM,
    FuzzScenario,
    build_machine,
    check_buildable,
    is_fuzz_scenario,
    op_from_data,
    op_to_data,
    parse_scenario,
    to_toml,
)
from yamabico.fuzz.strategies import machines
from yamabico.trace.sink import ListSink

from .helpers import ping_pong


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(machines())
def test_a_generated_machine_is_read_back_exactly(scenario: FuzzScenario) -> None:
    text = to_toml(scenario)
    assert is_fuzz_scenario(text)
    assert parse_scenario(text) == scenario
    assert to_toml(parse_scenario(text)) == text


def test_the_text_rebuilds_the_same_run() -> None:
    scenario = ping_pong()
    runs = []
    for s in (scenario, parse_scenario(to_toml(scenario))):
        sink = ListSink()
        build_machine(s, sink=sink).run(s.until_us)
        runs.append(sink.events)
    assert runs[0] == runs[1]
    assert len(runs[0]) > 30


@pytest.mark.parametrize(
    "op",
    [
        OpWait(),
        OpSleep(5),
        OpSend(("pu1", 3), 2, 1),
        OpSend("self", 0, 0),
        OpSend("sender", 300, 2),
        OpAlarm(-1, 256, 0),
        OpIo("nodev", 3),
        OpFault(),
    ],
)
def test_every_op_has_a_toml_form(op: object) -> None:
    assert op_from_data(op_to_data(op)) == op  # type: ignore[arg-type]


@pytest.mark.parametrize(
    "data",
    [
        [],
        ["jump"],
        ["send", 3, 1, 0],
        ["send", "self", "x", 0],
        ["compute"],
        ["io", 3, 1],
        ["alarm", 1, 2],
        "wait",
        ["wait", 1],
    ],
)
def test_a_malformed_op_is_refused(data: object) -> None:
    with pytest.raises(ScenarioError, match="op"):
        op_from_data(data)


GOOD = to_toml(ping_pong())


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda t: t.replace(f'form = "{FORM}"', 'form = "fuzz-0"'), "form"),
        (lambda t: t.replace("pool_bytes = 256", 'pool_bytes = "big"'), "pool_bytes"),
        (lambda t: t.replace('devices = ["echo"]', 'devices = ["laser"]'), "devices"),
        (lambda t: t.replace('data = "00"', 'data = "zz"'), "hex"),
        (lambda t: t.replace('to = ["pu1", 9]', "to = 9"), "address"),
        (lambda t: t + "[[pu]\n", "TOML"),
        (lambda t: "pu = 3\n" + t[t.index("[kernel]") : t.index("[[pu]]")], "array of tables"),
    ],
)
def test_a_malformed_scenario_is_refused_in_one_line(edit: object, message: str) -> None:
    text = edit(GOOD)  # type: ignore[operator]
    with pytest.raises(ScenarioError, match=message) as err:
        parse_scenario(text)
    assert "\n" not in str(err.value)


def test_a_scenario_the_kernel_refuses_is_a_scenario_error() -> None:
    text = GOOD.replace("pid = 9", "pid = 7")  # two processes with pid 7 on pu1
    with pytest.raises(ScenarioError, match="already exists"):
        check_buildable(parse_scenario(text))


def test_simulator_scenarios_are_not_fuzz_scenarios() -> None:
    assert not is_fuzz_scenario('[kernel]\ndemo = "relay"\n')
    assert not is_fuzz_scenario("not toml [")
