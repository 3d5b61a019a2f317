"""``/rcs/log``: every SVC and message as a line, levels raised for errors and faults."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.replay.helpers import kernel_events, read_rrd, replay_to
from yamabico.replay.logtext import MAX_PENDING
from yamabico.trace.events import (
    OK,
    Event,
    LinkRx,
    LinkTx,
    MsgDeliver,
    MsgReceive,
    MsgSend,
    Proc,
    RunEnd,
    State,
    Svc,
)


def lines(path: Path) -> list[tuple[int, str, str]]:
    """``(seq, level, text)`` of every /rcs/log row."""
    return [
        (r["seq"], r["TextLog:level"][0], r["TextLog:text"][0])
        for r in read_rrd(path).entity("/rcs/log")
    ]


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> tuple[list[Event], list[tuple[int, str, str]]]:
    events = kernel_events(until_us=20_000)
    path = tmp_path_factory.mktemp("log") / "run.rrd"
    replay_to(path, events)
    return events, lines(path)


def test_the_first_message_reads_as_the_paper_writes_it(
    run: tuple[list[Event], list[tuple[int, str, str]]],
) -> None:
    events, got = run
    send = next(e for e in events if isinstance(e, MsgSend) and e.src_pid == 1)
    assert (send.seq, "INFO", "brain/WALW send → brain/FLW <0> start") in got


def test_every_svc_and_message_event_has_exactly_one_line(
    run: tuple[list[Event], list[tuple[int, str, str]]],
) -> None:
    events, got = run
    logged = (Svc, MsgSend, MsgDeliver, MsgReceive, LinkTx, LinkRx, Proc, RunEnd)
    want = [
        e.seq
        for e in events
        if isinstance(e, logged) and not (isinstance(e, Svc) and e.svc == "send" and e.status == OK)
    ]
    assert [seq for seq, _, _ in got] == want
    assert not any(isinstance(e, State) and e.seq in {s for s, _, _ in got} for e in events)


def test_a_child_answering_its_parent_is_named_by_the_childs_output_table(
    run: tuple[list[Event], list[tuple[int, str, str]]],
) -> None:
    _, got = run
    texts = [t for _, _, t in got]
    assert "brain/FLW send → brain/WALW <0 010203> the left wall changed" in texts
    assert "brain/WALW receive ← brain/FLW <0 010203> the left wall changed" in texts
    assert "brain/WALW send → sonar/SONAR <3 0f> read once" in texts
    assert "brain/RCS send → brain/WALW <0> start" in texts  # the job command


def test_queueing_links_and_boot_are_debug_lines(
    run: tuple[list[Event], list[tuple[int, str, str]]],
) -> None:
    events, got = run
    by_seq = {seq: (level, text) for seq, level, text in got}
    tx = next(e for e in events if isinstance(e, LinkTx))
    assert by_seq[tx.seq] == ("DEBUG", f"link brain-sonar: msg {tx.msg} brain → sonar")
    proc = next(e for e in events if isinstance(e, Proc) and e.name == "WALW")
    assert by_seq[proc.seq] == (
        "DEBUG",
        "brain/WALW exists: pid 1, priority 20, program walw; children brain/FLW; "
        "servers sonar/SONAR",
    )


def test_an_svc_error_raises_the_line_to_warn(tmp_path: Path) -> None:
    events = kernel_events(until_us=5_000)
    bad = Svc(
        seq=events[-1].seq,
        t=events[-1].t,
        pu="brain",
        pid=1,
        svc="send",
        args={"dst": ["brain", 9], "len": 1, "key": 0},
        status="ENOPROC",
    )
    path = tmp_path / "bad.rrd"
    replay_to(path, [*events[:-1], bad], check=False)
    assert lines(path)[-2] == (
        bad.seq,
        "WARN",
        "brain/WALW send → brain/#9 (key 0, 1 bytes) failed: ENOPROC",
    )


def test_pending_messages_are_bounded(tmp_path: Path) -> None:
    """A log of messages never received keeps at most MAX_PENDING of them in memory."""
    from yamabico.replay.columns import Recorder
    from yamabico.replay.logtext import RcsLog
    from yamabico.replay.names import ProcessTable

    log = RcsLog(Recorder(None, lambda: None), ProcessTable())  # type: ignore[arg-type]
    for i in range(MAX_PENDING + 10):
        log.on_send(
            MsgSend(
                seq=i,
                t=i,
                pu="a",
                msg=i,
                src_pu="a",
                src_pid=1,
                dst_pu="a",
                dst_pid=2,
                len=0,
                key=None,
                data="",
                buf=i,
            )
        )
    assert len(log._pending) == MAX_PENDING
    log.on_receive(MsgReceive(seq=0, t=0, pu="a", msg=0, pid=2))  # forgotten: shown by id
    assert log.track.rows[-1][2] == "a/#2 receive msg 0"
