"""Topics and fields: the /sim/* fields equal the simulator's channels, the messages'
parameters decode as docs/programs.md writes them, clearance is the exact distance."""

from __future__ import annotations

from typing import cast

import msgspec

from yamabico.props import check, topics
from yamabico.props.compiler import _get
from yamabico.sim.channels import SCHEMAS
from yamabico.trace.events import Event, MsgReceive, MsgSend, Proc, RunEnd


def test_sim_fields_are_the_channels_fields_and_the_derived_ones() -> None:
    derived = {"/sim/world": {"has_exit"}, "/sim/pose": set(topics.POSE_DERIVED)}
    for topic, cls in SCHEMAS.items():
        recorded = {f.encode_name for f in msgspec.structs.fields(cls)}
        assert topics.SIM_FIELDS[topic] == recorded | derived.get(topic, set()), topic


def _ctx() -> topics.Context:
    ctx = topics.Context(join=True, pose_derived=True)
    walw = ("brain", 1)
    for pu, pid, name in [("brain", 1, "WALW"), ("brain", 2, "FLW"), ("leg", 1, "LEG")]:
        children = [("brain", 2)] if (pu, pid) == walw else []
        servers = [("leg", 1)] if (pu, pid) == walw else []
        ctx.note_proc(
            Proc(
                seq=0,
                t=0,
                pu=pu,
                pid=pid,
                name=name,
                priority=1,
                program="x",
                children=children,
                servers=servers,
            )
        )
    return ctx


def _send(src: tuple[str, int], dst: tuple[str, int], data: bytes) -> MsgSend:
    return MsgSend(
        seq=1,
        t=0,
        pu=src[0],
        msg=7,
        src_pu=src[0],
        src_pid=src[1],
        dst_pu=dst[0],
        dst_pid=dst[1],
        len=len(data),
        key=data[0] if data else None,
        data=data.hex(),
        buf=0,
    )


def test_message_parameters_decode_by_who_sends_to_whom() -> None:
    ctx = _ctx()
    # <2 d r v f> to LEG (an input message): d = 4.4 degrees, r = 50, v = 30, f = 0
    f = ctx.message_fields(_send(("brain", 1), ("leg", 1), bytes.fromhex("02002c0032001e00")))
    assert f["src"] == "brain/WALW" and f["dst_name"] == "LEG"
    assert f["args"] == {"d": 44, "r": 50, "v": 30, "f": 0}
    # <3 psi> from FLW to its parent (an output message), psi negative
    f = ctx.message_fields(_send(("brain", 2), ("brain", 1), bytes.fromhex("03ffec")))
    assert f["args"] == {"psi": -20}
    # <1 k> from LEG, a server of WALW (a reply)
    f = ctx.message_fields(_send(("leg", 1), ("brain", 1), bytes.fromhex("0102")))
    assert f["args"] == {"k": 2}
    # a job command from RCS, and a message cut short: what is there is decoded
    f = ctx.message_fields(_send(("brain", 0), ("brain", 1), bytes.fromhex("0200")))
    assert f["src_name"] == "RCS" and f["args"] == {}


def test_clearance_is_the_distance_to_the_nearest_wall_less_the_radius() -> None:
    ctx = _ctx()
    ctx.sample(
        "/sim/world",
        0,
        {"walls": [[0, 0, 10, 0], [0, 3, 10, 3]], "exit": [9, 1.5, 0.5], "robot_radius": 0.2},
    )
    rec = ctx.sample("/sim/pose", 5, {"t": 5, "x": 2.0, "y": 1.0, "theta": 0.0})
    assert abs(rec["wall_distance"] - 1.0) < 1e-12 and abs(rec["clearance"] - 0.8) < 1e-12
    assert rec["in_exit"] is False
    rec = ctx.sample("/sim/pose", 6, {"t": 6, "x": 9.1, "y": 1.6, "theta": 0.0})
    assert rec["in_exit"] is True
    rec = ctx.sample("/sim/pose", 7, {"t": 7, "x": -3.0, "y": 4.0, "theta": 0.0})
    assert abs(rec["wall_distance"] - 10**0.5) < 1e-12  # to the end point (0, 3)


def _lean(fields: dict[str, frozenset[str]]) -> topics.Context:
    full = _ctx()
    ctx = topics.Context(join=True, pose_derived=True, fields=fields)
    ctx.names, ctx.children, ctx.servers = full.names, full.children, full.servers
    return ctx


def test_lean_records_hold_the_read_fields_with_the_full_records_values() -> None:
    send = _send(("brain", 1), ("leg", 1), bytes.fromhex("02002c0032001e00"))
    receive: Event = cast(Event, MsgReceive(seq=2, t=5, pu="leg", msg=7, pid=1))
    full, lean = (
        _ctx(),
        _lean(
            {
                "msg_send": frozenset({"dst_name", "args", "t"}),
                "msg_receive": frozenset({"src", "key", "pid", "process"}),
            }
        ),
    )
    for ev, want in [(send, {"dst_name", "args", "t"}), (receive, {"src", "key", "pid"})]:
        expected = full.kernel(ev)
        got = lean.kernel(ev)
        # What a predicate reads (compiler._get decodes a message's args when read).
        assert {f: _get(got, (f,)) for f in want} == {f: expected[f] for f in want}
        assert set(got) <= set(expected)
    assert _get(lean.kernel(send), ("args", "d")) == 44
    # Fields no property reads are not built.
    assert "src_name" not in lean.kernel(send) and "data" not in lean.kernel(send)


def test_a_message_decodes_by_the_processes_of_its_time() -> None:
    # LEG's reply <1 k> to WALW, its client: decoded as a reply. A later proc event that
    # drops LEG from WALW's servers must not change what the sent message reads.
    ctx = _lean({"msg_send": frozenset({"args"})})
    rec = ctx.kernel(_send(("leg", 1), ("brain", 1), bytes.fromhex("0102")))
    ctx.note_proc(
        Proc(
            seq=3,
            t=1,
            pu="brain",
            pid=1,
            name="WALW",
            priority=1,
            program="x",
            children=[],
            servers=[],
        )
    )
    assert _get(rec, ("args",)) == {"k": 2}
    again = ctx.kernel(_send(("leg", 1), ("brain", 1), bytes.fromhex("0102")))
    assert _get(again, ("args",)) != {"k": 2}  # now LEG is no server: another layout


def test_a_property_reading_a_derived_field_sees_it() -> None:
    events: list[Event] = [
        *_procs(),
        _send(("brain", 1), ("leg", 1), bytes.fromhex("02002c0032001e00")),
        cast(Event, RunEnd(seq=2, t=10, pu="brain", t_end=10, reason="duration")),
    ]
    hit = check(events, 'globally: no msg_send {dst_name = "LEG" and args.d = 44}')
    assert hit.result(hit.results[0].id).count == 1
    miss = check(events, 'globally: no msg_send {dst_name = "LEG" and args.d = 45}')
    assert miss.ok
    # And through an alias, on a later event of the message (the join).
    receive: Event = cast(Event, MsgReceive(seq=2, t=5, pu="leg", msg=7, pid=1))
    text = (
        'globally: msg_send as S {dst_name = "LEG"} causes '
        "msg_receive {args.d = @S.args.d and src = @S.src} within 5 us"
    )
    assert check([*events[:-1], receive, events[-1]], text).ok
    late = check([*events[:-1], events[-1]], text)
    assert late.results[0].count == 1


def _procs() -> list[Event]:
    walw = ("brain", 1)
    return [
        cast(
            Event,
            Proc(
                seq=0,
                t=0,
                pu=pu,
                pid=pid,
                name=name,
                priority=1,
                program="x",
                children=[("brain", 2)] if (pu, pid) == walw else [],
                servers=[("leg", 1)] if (pu, pid) == walw else [],
            ),
        )
        for pu, pid, name in [("brain", 1, "WALW"), ("brain", 2, "FLW"), ("leg", 1, "LEG")]
    ]
