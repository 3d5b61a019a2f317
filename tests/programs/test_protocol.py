"""The SONAR input table of protocol.py is the format SONAR reads.

A request is encoded field by field in the order the table documents, sent to a
real SONAR process over a link, and SONAR's answer is checked: a table that names
the fields in the wrong order gives a request SONAR does not understand.
"""

from __future__ import annotations

import importlib
import re
from collections.abc import Generator
from typing import Any

from yamabico.kernel import SVC, Context, Machine, Send, Wait
from yamabico.programs import protocol as p
from yamabico.programs.sonar import sonar
from yamabico.sim.devices import Body, SonarDevice
from yamabico.sim.locomotion import Pose
from yamabico.sim.sonar import SonarModel
from yamabico.sim.world import World, walls_from_lists


def documented(doc: str, key: int) -> list[str]:
    """The fields after the key of ``<key ...>`` in the SONAR input table of ``doc``."""
    (form,) = re.findall(rf"``<{key}((?: [^`>]+)*)>``\s", doc.split("Leg PU")[0])
    fields: list[str] = form.split()
    return fields


def encode(fields: list[str], values: dict[str, int]) -> bytes:
    """The bytes after the key: ``name:u16...`` is two bytes, any other field one."""
    out = b""
    for f in fields:
        name, _, kind = f.partition(":")
        out += p.u16(values[name]) if kind.startswith("u16") else bytes([values[name]])
    return out


def ask_sonar(request: bytes) -> list[bytes]:
    """Send ``request`` to SONAR from a brain process; what SONAR answers in 2 s.

    The robot stands at (1, 1) facing +x, 0.5 m from a wall in front (0.3 m from
    its front transducer); nothing is in range on the right.
    """
    got: list[bytes] = []

    def probe(ctx: Context) -> Generator[SVC, Any, None]:
        yield Send(ctx.servers[0], request)
        while True:
            msg = yield Wait()
            got.append(msg.data)

    m = Machine(seed=0)
    m.add_pu("brain")
    m.add_pu("sonar", pool_bytes=1024)
    m.add_link("brain", "sonar", per_msg_us=500, per_byte_us=1040)
    m.add_process("brain", 1, "PROBE", probe, priority=10, servers=[("sonar", 1)])
    m.add_process("sonar", 1, "SONAR", sonar, priority=50)
    world = World(walls_from_lists([[1.5, 0, 1.5, 2]]))
    body = Body(0, Pose(1.0, 1.0, 0.0))
    m.add_device("sonar", "sonar", SonarDevice(m, world, body, SonarModel(noise_sd=0.0)))
    m.run(2_000_000)
    return got


def test_the_documented_watch_request_is_the_one_sonar_reads() -> None:
    fields = documented(p.__doc__ or "", p.S_WATCH)
    assert [f.partition(":")[0] for f in fields] == ["trig", "near", "mask"]
    request = bytes([p.S_WATCH]) + encode(fields, {"trig": p.FRONT, "near": 40, "mask": p.RIGHT})
    (answer,) = ask_sonar(request)
    report = p.decode_report(answer)
    assert report is not None and report.key == p.S_WATCH
    assert report.mask == p.FRONT | p.RIGHT  # the ranges of trig | mask
    front = report.get(p.FRONT)
    assert front is not None and abs(front - 0.3) < 0.01 and report.get(p.RIGHT) is None


def test_the_old_watch_row_gives_a_request_sonar_ignores() -> None:
    """Planted fault: the row as it was, ``<2 mask near:u16cm>``."""
    planted = (p.__doc__ or "").replace("<2 trig near:u16cm mask>", "<2 mask near:u16cm>")
    fields = documented(planted, p.S_WATCH)
    request = bytes([p.S_WATCH]) + encode(fields, {"mask": p.FRONT, "near": 40})
    assert ask_sonar(request) == []


def test_protocol_and_sonar_document_the_same_watch() -> None:
    sonar_module = importlib.import_module("yamabico.programs.sonar")  # not the function
    watch = "<2 trig near:u16cm mask>"
    assert watch in (p.__doc__ or "") and watch in (sonar_module.__doc__ or "")
