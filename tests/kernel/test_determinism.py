"""A run is a pure function of its configuration and seed: same events, same bytes."""

from __future__ import annotations

import hashlib
from collections.abc import Generator
from pathlib import Path
from typing import Any

from yamabico.kernel import SVC, Alarm, Compute, Context, Io, IoResult, Machine, Send, Wait
from yamabico.kernel.device import DeviceCall
from yamabico.trace import ListSink
from yamabico.trace.events import encode
from yamabico.trace.sink import Sink
from yamabico.trace.writer import McapWriter


def parent(ctx: Context) -> Generator[SVC, Any, None]:
    for child in ctx.children:
        yield Send(child, b"\x00")  # <0> start
    while True:
        yield Alarm(7_000, b"\x02")
        msg = yield Wait()
        if msg.from_rcs:
            for child in ctx.children:
                yield Send(child, bytes([2, msg.msg % 256]))  # <2 t> change parameter


def child(ctx: Context) -> Generator[SVC, Any, None]:
    boss = None
    while True:
        msg = yield Wait()
        boss = msg.sender if boss is None else boss  # register A
        reading = yield Io("noise", b"")
        yield Compute(reading.data[0] * 10)
        yield Send(boss, b"\x01" + reading.data)


def build(sink: Sink, seed: int) -> Machine:
    m = Machine(seed=seed, sink=sink)
    m.add_pu("brain")
    m.add_pu("sonar")
    m.add_link("brain", "sonar", per_msg_us=300, per_byte_us=40)

    def noise(call: DeviceCall) -> IoResult:
        return IoResult("ok", bytes([m.rng.randrange(256)]))

    m.add_device("sonar", "noise", noise)
    m.add_process("brain", 1, "PARENT", parent, priority=5, children=[("sonar", 1), ("sonar", 2)])
    m.add_process("sonar", 1, "C1", child, priority=3)
    m.add_process("sonar", 2, "C2", child, priority=4)
    m.job(20_000, ("brain", 1), b"\x00")
    return m


def test_the_same_run_twice_gives_identical_events() -> None:
    runs = []
    for _ in range(2):
        sink = ListSink()
        build(sink, seed=11).run(400_000)
        runs.append([encode(e) for e in sink.events])
    assert runs[0] == runs[1]
    assert len(runs[0]) > 500


def test_another_seed_gives_another_run() -> None:
    a, b = ListSink(), ListSink()
    build(a, seed=1).run(200_000)
    build(b, seed=2).run(200_000)
    assert [encode(e) for e in a.events] != [encode(e) for e in b.events]


def test_the_same_run_twice_gives_identical_mcap_bytes(tmp_path: Path) -> None:
    digests = []
    for i in range(2):
        path = tmp_path / f"run{i}.mcap"
        with McapWriter(path, scenario_name="determinism", scenario_text="", seed=11) as writer:
            build(writer, seed=11).run(400_000)
        digests.append(hashlib.sha256(path.read_bytes()).hexdigest())
    assert digests[0] == digests[1]
