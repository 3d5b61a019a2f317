"""The one program that interprets instruction lists, on the real kernel."""

from __future__ import annotations

from yamabico.fuzz.ops import OpCompute, OpFault, OpSend, OpSleep, OpWait, payload
from yamabico.fuzz.scenario import FuzzScenario, JobSpec, ProcessSpec, PuSpec, build_machine
from yamabico.trace.events import Fault, MsgSend, Svc
from yamabico.trace.sink import ListSink


def run(*processes: ProcessSpec, jobs: tuple[JobSpec, ...] = ()) -> ListSink:
    scenario = FuzzScenario(pus=(PuSpec("pu0", 2048, ("echo",)),), processes=processes, jobs=jobs)
    sink = ListSink()
    build_machine(scenario, sink=sink).run(scenario.until_us)
    return sink


def svcs(sink: ListSink) -> list[tuple[int, str, str]]:
    return [(e.pid, e.svc, e.status) for e in sink.events if isinstance(e, Svc)]


def test_payload_is_keyed_and_sized() -> None:
    assert payload(0, 3) == b""
    assert payload(1, 3) == b"\x03"
    assert len(payload(300, 1)) == 300 and payload(300, 1)[0] == 1


def test_a_program_runs_its_list_once_then_waits_for_ever() -> None:
    sink = run(ProcessSpec("pu0", 1, "a", 1, ops=(OpCompute(10), OpSleep(100))))
    assert svcs(sink) == [
        (1, "compute", "ok"),
        (1, "alarm", "ok"),
        (1, "wait", "ok"),  # takes the alarm's message: queue was empty, woken by RCS
        (1, "wait", "ok"),  # the list is done: it waits for ever
    ]


def test_a_reply_goes_to_register_a() -> None:
    sink = run(
        ProcessSpec(
            "pu0", 1, "parent", 2, children=(("pu0", 2),), ops=(OpSend(("pu0", 2), 1, 0), OpWait())
        ),
        ProcessSpec("pu0", 2, "child", 1, ops=(OpWait(), OpSend("sender", 2, 1))),
    )
    sends = [(e.src_pid, e.dst_pid, e.data) for e in sink.events if isinstance(e, MsgSend)]
    assert sends == [(1, 2, "00"), (2, 1, "0108")]


def test_a_reply_before_any_message_goes_to_rcs_and_fails() -> None:
    sink = run(ProcessSpec("pu0", 1, "a", 1, ops=(OpSend("sender", 1, 0),)))
    assert svcs(sink)[0] == (1, "send", "ENOPROC")


def test_a_fault_op_faults_the_process_and_the_rest_runs_on() -> None:
    sink = run(
        ProcessSpec("pu0", 1, "a", 2, ops=(OpFault(), OpCompute(5))),
        ProcessSpec("pu0", 2, "b", 1, ops=(OpCompute(5),)),
    )
    faults = [(e.pid, e.error) for e in sink.events if isinstance(e, Fault)]
    assert len(faults) == 1 and faults[0][0] == 1 and "not an SVC" in faults[0][1]
    assert (2, "compute", "ok") in svcs(sink)
    assert (1, "compute", "ok") not in svcs(sink)


def test_bad_calls_come_back_as_statuses() -> None:
    sink = run(
        ProcessSpec(
            "pu0",
            1,
            "a",
            1,
            servers=(("pu0", 2),),
            ops=(
                OpSend("self", 1, 0),
                OpSend(("pu0", 99), 1, 0),
                OpSend(("pu0", 2), 256, 0),
                OpSend(("nowhere", 1), 0, 0),
                OpCompute(-1),
            ),
        ),
        ProcessSpec("pu0", 2, "b", 0),
    )
    assert [(svc, s) for pid, svc, s in svcs(sink) if pid == 1] == [
        ("send", "ESELF"),
        ("send", "ENOPROC"),
        ("send", "EINVAL"),
        ("send", "ENOPROC"),
        ("compute", "EINVAL"),
        ("wait", "ok"),  # the list is done; the process goes on
    ]
