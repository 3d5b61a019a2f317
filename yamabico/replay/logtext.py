"""``/rcs/log``: every SVC and message of the trace as a line of text.

Examples of the lines (``pu/NAME``; pid 0 is ``RCS``)::

    brain/WALW send → brain/FLW <0> start
    brain/FLW receive ← brain/WALW <0> start
    brain/FLW compute 300 us
    brain/WALW send → leg/#9 failed: ENOPROC            (WARN)
    brain/CD fault: ZeroDivisionError: division by zero  (ERROR)

A successful ``send`` SVC is written once, at its ``msg_send`` event (which
carries the bytes); an SVC with an error status raises the line to WARN and a
fault to ERROR. Queueing and link traffic are DEBUG lines, so the viewer's
level filter hides them by default.
"""

from __future__ import annotations

from typing import Any, Final

import msgspec

from yamabico.replay import protocol
from yamabico.replay.columns import Recorder, Track, text_log
from yamabico.replay.names import ProcessTable
from yamabico.replay.protocol import describe
from yamabico.trace.events import (
    OK,
    Fault,
    LinkRx,
    LinkTx,
    MsgDeliver,
    MsgReceive,
    MsgSend,
    Proc,
    RunEnd,
    Svc,
)

LOG_ENTITY: Final = "/rcs/log"

# Rerun's text log levels.
ERROR: Final = "ERROR"
WARN: Final = "WARN"
INFO: Final = "INFO"
DEBUG: Final = "DEBUG"

#: Messages remembered between their send and their receive (for the receive line);
#: beyond it the oldest is forgotten, so a log of lost messages keeps memory bounded.
MAX_PENDING: Final = 100_000
#: Distinct (sender, receiver, key) whose names are kept for reuse.
MAX_ROUTES: Final = 65_536

_encode = msgspec.json.encode


class RcsLog:
    """Builds the ``/rcs/log`` lines, one streaming pass over the events."""

    def __init__(self, recorder: Recorder, procs: ProcessTable) -> None:
        self._procs = procs
        self._label = procs.label
        self._labels = procs.labels
        self.track = Track(recorder, LOG_ENTITY, text_log, 4)
        self._add = self.track.flat.extend
        # msg id -> (sender label, the message in the paper's notation)
        self._pending: dict[int, tuple[str, str]] = {}
        # (src pu, src pid, dst pu, dst pid, key) -> (sender, start of the line, meaning)
        self._routes: dict[tuple[str, int, str, int, int | None], tuple[str, str, str | None]] = {}
        # (pu, pid) -> the line of its wait SVC
        self._waits: dict[tuple[str, int], str] = {}
        # (pu, pid, svc, status, args as JSON) -> (line, level) of other SVCs
        self._svcs: dict[tuple[str, int, str, str, bytes], tuple[str, str]] = {}
        self._boot: list[Proc] = []

    def line(self, t_us: int, seq: int, text: str, level: str = INFO) -> None:
        """Add one line at ``t_us`` / ``seq``."""
        self._add((t_us, seq, text, level))

    def on_proc(self, ev: Proc) -> None:
        """A process exists: its line waits for the end of boot, to name its children."""
        self._boot.append(ev)
        self._waits.clear()  # a proc event after boot may name a process seen already
        self._svcs.clear()

    def boot_done(self) -> None:
        """Write the lines of the processes declared so far (every name is known now)."""
        label = self._procs.label
        for ev in self._boot:
            text = f"{label(ev.pu, ev.pid)} exists: pid {ev.pid}, priority {ev.priority}, "
            text += f"program {ev.program}"
            for what, addresses in (("children", ev.children), ("servers", ev.servers)):
                if addresses:
                    text += f"; {what} " + ", ".join(label(p, i) for p, i in addresses)
            self._add((ev.t, ev.seq, text, DEBUG))
        self._boot.clear()

    def on_svc(self, ev: Svc) -> None:
        """An SVC as it took effect."""
        svc, status = ev.svc, ev.status
        if status == OK:
            if svc == "wait":  # the commonest SVC: no arguments to show, one line per process
                address = (ev.pu, ev.pid)
                text = self._waits.get(address)
                if text is None:
                    text = self._waits[address] = f"{self._label(ev.pu, ev.pid)} wait"
                self._add((ev.t, ev.seq, text, INFO))
                return
            if svc == "send":
                return  # written at its msg_send, which carries the bytes
        # Most SVCs repeat with the same arguments (compute 300 us, alarm, io): their
        # lines are kept (as the same string objects, which Arrow converts faster).
        key: tuple[str, int, str, str, bytes] | None
        try:  # (the arguments as JSON: 1, 1.0 and true are different lines)
            key = (ev.pu, ev.pid, svc, status, _encode(ev.args))
        except TypeError:  # an argument JSON cannot hold (an in-memory trace)
            key = None
        line = self._svcs.get(key) if key is not None else None
        if line is None:
            text = f"{self._label(ev.pu, ev.pid)} {svc}"
            text += _svc_args(self._procs, ev.pu, svc, ev.args)
            line = (f"{text} failed: {status}", WARN) if status != OK else (text, INFO)
            if key is not None:
                if len(self._svcs) >= MAX_ROUTES:
                    self._svcs.clear()
                self._svcs[key] = line
        self._add((ev.t, ev.seq, *line))

    def on_send(self, ev: MsgSend) -> None:
        """A message created: the paper's ``send``."""
        route = (ev.src_pu, ev.src_pid, ev.dst_pu, ev.dst_pid, ev.key)
        known = self._routes.get(route)
        if known is None:
            if len(self._routes) >= MAX_ROUTES:
                self._routes.clear()
            known = self._routes[route] = self._route(ev)
        sender, head, meaning = known
        message = describe(ev.data, ev.key, meaning)
        pending = self._pending
        pending[ev.msg] = (sender, message)
        if len(pending) > MAX_PENDING:
            del pending[next(iter(pending))]
        self._add((ev.t, ev.seq, head + message, INFO))

    def _route(self, ev: MsgSend) -> tuple[str, str, str | None]:
        """``(sender, "sender send → receiver ", meaning)`` of a sender, receiver and key
        (cached: they repeat)."""
        procs = self._procs
        src, dst = (ev.src_pu, ev.src_pid), (ev.dst_pu, ev.dst_pid)
        meaning = protocol.label(
            procs.names.get(src), procs.names.get(dst), ev.key, procs.relation(src, dst)
        )
        sender = procs.label(*src)
        return sender, f"{sender} send → {procs.label(*dst)} ", meaning

    def on_deliver(self, ev: MsgDeliver) -> None:
        """A message queued for its receiver."""
        known = self._pending.get(ev.msg)
        who = self._labels.get((ev.pu, ev.pid)) or self._label(ev.pu, ev.pid)
        # (one string built, not two: there is a line per message)
        text = f"{who} queued {known[1]} from {known[0]}" if known else f"{who} queued msg {ev.msg}"
        self._add((ev.t, ev.seq, text, DEBUG))

    def on_receive(self, ev: MsgReceive) -> None:
        """The receiver took the message through ``wait``."""
        known = self._pending.pop(ev.msg, None)
        who = self._labels.get((ev.pu, ev.pid)) or self._label(ev.pu, ev.pid)
        text = f"{who} receive ← {known[0]} {known[1]}" if known else f"{who} receive msg {ev.msg}"
        self._add((ev.t, ev.seq, text, INFO))

    def on_link_tx(self, ev: LinkTx) -> None:
        """A message starts crossing a link."""
        text = f"link {ev.link}: msg {ev.msg} {ev.pu} → {ev.to_pu}"
        self._add((ev.t, ev.seq, text, DEBUG))

    def on_link_rx(self, ev: LinkRx) -> None:
        """A message has crossed a link."""
        self._add((ev.t, ev.seq, f"link {ev.link}: msg {ev.msg} arrived at {ev.pu}", DEBUG))

    def on_fault(self, ev: Fault) -> None:
        """A process's crash: it is never scheduled again."""
        text = f"{self._label(ev.pu, ev.pid)} fault: {ev.error}"
        self._add((ev.t, ev.seq, text, ERROR))

    def on_run_end(self, ev: RunEnd) -> None:
        """The last event of a complete log."""
        self.line(ev.t, ev.seq, f"run end: {ev.reason} at t = {ev.t_end / 1e6:.6f} s")


def _svc_args(procs: ProcessTable, pu: str, svc: str, args: dict[str, Any]) -> str:
    """The arguments of an SVC as a log line shows them."""
    if svc == "wait":
        return ""
    if svc == "compute":
        return f" {args.get('us')} us"
    if svc == "alarm":
        return f" in {args.get('us')} us ({args.get('len')} bytes)"
    if svc == "send":
        dst = args.get("dst")
        if isinstance(dst, list) and len(dst) == 2:
            target = procs.label(str(dst[0]), dst[1]) if isinstance(dst[1], int) else str(dst)
        elif isinstance(dst, int):
            target = procs.label(pu, dst)
        else:
            target = str(dst)
        return f" → {target} (key {args.get('key')}, {args.get('len')} bytes)"
    if svc == "io":
        reply = args.get("reply") or ""
        return f" {args.get('device')} ({args.get('len')} bytes) → {reply or 'no data'}"
    return "".join(f" {k}={v}" for k, v in args.items())
