"""Foxglove's well-known message types beside the trace, so Foxglove (or Lichtblick) opens a
log with its 3D panel, its log panel and its timeline already filled.

The schemas are Foxglove's own published JSON Schemas (MIT, vendored unchanged under
``schemas/foxglove/``); Foxglove recognises a channel by its schema *name*
(``foxglove.FrameTransform``, ...), so these channels use exactly those names, schema
encoding ``jsonschema`` and message encoding ``json``, with times as ``{sec, nsec}``.

This module holds what depends on the trace alone: the schemas, the time stamps and
:class:`FoxgloveLog`, which turns the kernel's events into ``foxglove.Log`` lines. The
simulator's scene (walls, robot, sonar beams) is drawn by ``yamabico.sim.foxglove``.
These channels are *not* part of the trace contract: the verifier and the replay
ignore them (``docs/trace-format.md``, "Foxglove channels").
"""

from __future__ import annotations

import json
from functools import cache
from importlib import resources
from typing import Any, Final

import msgspec

from yamabico.trace.events import OK, Event, Fault, MsgReceive, MsgSend, Proc, RunEnd, Svc
from yamabico.trace.records import events as events_of
from yamabico.trace.writer import McapWriter

TF_TOPIC: Final = "/foxglove/tf"
SCENE_TOPIC: Final = "/foxglove/scene"
POSE_TOPIC: Final = "/foxglove/pose"
LOG_TOPIC: Final = "/foxglove/log"

FRAME_TRANSFORM: Final = "foxglove.FrameTransform"
SCENE_UPDATE: Final = "foxglove.SceneUpdate"
POSE_IN_FRAME: Final = "foxglove.PoseInFrame"
LOG: Final = "foxglove.Log"

#: Topic -> the schema it carries.
TOPIC_SCHEMAS: Final = {
    TF_TOPIC: FRAME_TRANSFORM,
    SCENE_TOPIC: SCENE_UPDATE,
    POSE_TOPIC: POSE_IN_FRAME,
    LOG_TOPIC: LOG,
}

#: foxglove.LogLevel
DEBUG: Final = 1
INFO: Final = 2
WARNING: Final = 3
ERROR: Final = 4

#: Messages remembered between their send and their receive (for the receive line);
#: beyond it the oldest is forgotten, so a log of lost messages keeps memory bounded.
MAX_PENDING: Final = 100_000

#: The kinds of event that may have a log line (state changes, buffers and links never do).
_LOGGED: Final = frozenset({Svc, MsgSend, MsgReceive, Proc, Fault, RunEnd})

_NS_PER_S: Final = 1_000_000_000
_NS_PER_US: Final = 1000


@cache
def schema(name: str) -> dict[str, Any]:
    """Foxglove's JSON Schema for ``name`` (e.g. ``foxglove.Log``), as vendored."""
    file = name.removeprefix("foxglove.") + ".json"
    text = (resources.files("yamabico.trace") / "schemas" / "foxglove" / file).read_text("utf-8")
    loaded: dict[str, Any] = json.loads(text)
    if loaded.get("title") != name:
        raise ValueError(f"schemas/foxglove/{file} is not {name}")
    return loaded


def stamp(t_us: int, start_time_ns: int) -> dict[str, int]:
    """The Foxglove time ``{sec, nsec}`` of virtual time ``t_us`` in a run that started at
    ``start_time_ns`` (ns since the Unix epoch); never negative."""
    t_ns = max(start_time_ns + t_us * _NS_PER_US, 0)
    return {"sec": t_ns // _NS_PER_S, "nsec": t_ns % _NS_PER_S}


def register(writer: McapWriter, topic: str) -> None:
    """Add the Foxglove channel ``topic`` to ``writer`` with its Foxglove schema."""
    writer.add_channel(topic, schema(TOPIC_SCHEMAS[topic]))


def _key(key: int | None) -> str:
    return "<>" if key is None else f"<{key}>"


def _arg(value: Any) -> str:
    """An SVC argument as the log writes it: an address ``[pu, pid]`` as ``pu/pid``."""
    if isinstance(value, list) and len(value) == 2 and isinstance(value[0], str):
        return f"{value[0]}/{value[1]}"
    return str(value)


class FoxgloveLog:
    """A sink in front of the writer: each SVC, message, fault and the run's end also as a
    ``foxglove.Log`` line on ``/foxglove/log``.

    The lines say what ``/rcs/log`` says in the replay, in the paper's words: a
    successful ``send`` is written once, at its ``msg_send`` (which carries the key
    and length); an SVC with an error status is a WARNING, a fault an ERROR. The
    line's ``name`` is ``pu/NAME`` (pid 0 is ``RCS``), its ``file`` and ``line`` point
    at the event it comes from (``/rcs/events``, the event's ``seq``). State changes,
    buffers and link traffic are left to the trace: the log would only repeat them.
    """

    def __init__(self, writer: McapWriter, start_time_ns: int) -> None:
        self._writer = writer
        self._emit = writer.emit
        self._start_ns = start_time_ns
        self._encode = msgspec.json.Encoder().encode
        self._names: dict[tuple[str, int], str] = {}
        # msg id -> (sender label, key)
        self._pending: dict[int, tuple[str, str]] = {}
        register(writer, LOG_TOPIC)
        self.lines = 0

    def label(self, pu: str, pid: int) -> str:
        """``pu/NAME`` of a process (``pu/RCS`` for pid 0, ``pu/#pid`` when unknown)."""
        name = self._names.get((pu, pid))
        if name is None:
            name = "RCS" if pid == 0 else f"#{pid}"
        return f"{pu}/{name}"

    def emit(self, event: Event) -> None:
        """Write ``event`` to the trace, then its log line (if it has one)."""
        self._emit(event)
        if type(event) in _LOGGED:
            self._log(event)

    def emit_batch(self, seq: int, records: list[Any]) -> None:
        """Write a batch of the kernel's records and their log lines, as :meth:`emit` would.

        One event at a time: a line follows nearly every other event, and between
        two lines a run of one to three events costs more to set up than to write.
        """
        emit, log, logged = self._emit, self._log, _LOGGED
        for event in events_of(seq, records):
            emit(event)
            if type(event) in logged:
                log(event)

    def _log(self, event: Event) -> None:
        """Write the log line of ``event``, if it has one."""
        kind = type(event)
        if kind is Svc:
            self._svc(event)  # type: ignore[arg-type]
        elif kind is MsgSend:
            ev: MsgSend = event  # type: ignore[assignment]
            sender = self.label(ev.src_pu, ev.src_pid)
            key = _key(ev.key)
            if len(self._pending) >= MAX_PENDING:
                del self._pending[next(iter(self._pending))]
            self._pending[ev.msg] = (sender, key)
            dst = self.label(ev.dst_pu, ev.dst_pid)
            self.write(event, sender, INFO, f"send → {dst} {key} {ev.len} bytes (msg {ev.msg})")
        elif kind is MsgReceive:
            rx: MsgReceive = event  # type: ignore[assignment]
            sender, key = self._pending.pop(rx.msg, ("?", "<?>"))
            self.write(
                event, self.label(rx.pu, rx.pid), INFO, f"receive ← {sender} {key} (msg {rx.msg})"
            )
        elif kind is Proc:
            p: Proc = event  # type: ignore[assignment]
            self._names[(p.pu, p.pid)] = p.name
            self.write(
                event,
                self.label(p.pu, p.pid),
                INFO,
                f"process {p.name} (program {p.program}, priority {p.priority})",
            )
        elif kind is Fault:
            f: Fault = event  # type: ignore[assignment]
            self.write(event, self.label(f.pu, f.pid), ERROR, f"fault: {f.error}")
        elif kind is RunEnd:
            r: RunEnd = event  # type: ignore[assignment]
            self.write(event, f"{r.pu}/RCS", INFO, f"run_end: {r.reason} at t = {r.t_end} us")

    def _svc(self, ev: Svc) -> None:
        if ev.svc == "send" and ev.status == OK:
            return  # its msg_send says it, with the message
        args = " ".join(f"{k}={_arg(v)}" for k, v in ev.args.items())
        text = f"{ev.svc} {args}".rstrip()
        if ev.status != OK:
            self.write(ev, self.label(ev.pu, ev.pid), WARNING, f"{text} failed: {ev.status}")
        else:
            self.write(ev, self.label(ev.pu, ev.pid), INFO, text)

    def write(self, event: Event, name: str, level: int, message: str) -> None:
        """Write one ``foxglove.Log`` line for ``event``."""
        line = {
            "timestamp": stamp(event.t, self._start_ns),
            "level": level,
            "message": message,
            "name": name,
            "file": "/rcs/events",
            "line": max(event.seq, 0),
        }
        self._writer.write_channel(LOG_TOPIC, event.t, self._encode(line))
        self.lines += 1
