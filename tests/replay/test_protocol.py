"""The paper's notation of messages and their names by who sent them to whom."""

from __future__ import annotations

from yamabico.replay.names import ProcessTable
from yamabico.replay.protocol import FROM_CHILD, FROM_OTHER, FROM_SERVER, describe, label
from yamabico.trace.events import Proc


def test_describe_writes_key_then_body() -> None:
    assert describe("00", 0, "start") == "<0> start"
    assert describe("020064", 2, None) == "<2 0064>"
    assert describe("", None, "finished") == "< > finished"
    assert describe("07" + "ab" * 40, 7, None) == "<7 " + "ab" * 16 + "…>"


def test_the_meaning_depends_on_who_sends_to_whom() -> None:
    assert label("RCS", "WALW", 0, FROM_OTHER) == "start"
    assert label("MF", "WALW", 0, FROM_CHILD) == "stationary obstacle found"
    assert label("CD", "FLW", None, FROM_CHILD) == "finished"
    assert label("LEG", "WALW", 0, FROM_SERVER) == "done"
    assert label("WALW", "LEG", 0, FROM_OTHER) == "walk straight"
    assert label("X", "Y", 9, FROM_OTHER) is None


def test_relations_come_from_the_proc_events() -> None:
    table = ProcessTable()
    table.add(
        Proc(
            seq=0,
            t=0,
            pu="brain",
            pid=1,
            name="WALW",
            priority=1,
            program="walw",
            children=[("brain", 2)],
            servers=[("leg", 1)],
        )
    )
    assert table.relation(("brain", 2), ("brain", 1)) == FROM_CHILD
    assert table.relation(("leg", 1), ("brain", 1)) == FROM_SERVER
    assert table.relation(("brain", 1), ("brain", 2)) == FROM_OTHER
    assert table.label("brain", 1) == "brain/WALW"
    assert table.label("brain", 0) == "brain/RCS"
    assert table.label("leg", 7) == "leg/#7"


def test_two_processes_of_one_name_get_distinct_tracks() -> None:
    table = ProcessTable()
    for pid in (1, 2):
        table.add(Proc(seq=pid, t=0, pu="b", pid=pid, name="W", priority=1, program="w"))
    assert table.entity("b", 1) == "/rcs/b/W"
    assert table.entity("b", 2) == "/rcs/b/W-2"
    assert table.entity("b", 3) == "/rcs/b/pid3"
