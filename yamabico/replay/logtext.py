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

from yamabico.replay import protocol
from yamabico.replay.columns import Recorder, Track, text_log
from yamabico.replay.names import ProcessTable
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


class RcsLog:
    """Builds the ``/rcs/log`` lines, one streaming pass over the events."""

    def __init__(self, recorder: Recorder, procs: ProcessTable) -> None:
        self._procs = procs
        self._label = procs.label
        self._labels = procs.labels
        self.track = Track(recorder, LOG_ENTITY, text_log)
        self._add = self.track.rows.append
        # msg id -> (sender label, the message in the paper's notation)
        self._pending: dict[int, tuple[str, str]] = {}
        # (src pu, src pid, dst pu, dst pid, key) -> (sender, receiver, meaning)
        self._routes: dict[tuple[str, int, str, int, int | None], tuple[str, str, str | None]] = {}
        self._boot: list[Proc] = []

    def line(self, t_us: int, seq: int, text: str, level: str = INFO) -> None:
        """Add one line at ``t_us`` / ``seq``."""
        self._add((t_us, seq, text, level))

    def on_proc(self, ev: Proc) -> None:
        """A process exists: its line waits for the end of boot, to name its children."""
        self._boot.append(ev)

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
            if svc == "send":
                return  # written at its msg_send, which carries the bytes
            if svc == "wait":  # the commonest SVC: no arguments to show
                who = self._labels.get((ev.pu, ev.pid)) or self._label(ev.pu, ev.pid)
                self._add((ev.t, ev.seq, f"{who} wait", INFO))
                return
        text = f"{self._label(ev.pu, ev.pid)} {svc}{_svc_args(self._procs, ev.pu, svc, ev.args)}"
        if status != OK:
            self._add((ev.t, ev.seq, f"{text} failed: {status}", WARN))
        else:
            self._add((ev.t, ev.seq, text, INFO))

    def on_send(self, ev: MsgSend) -> None:
        """A message created: the paper's ``send``."""
        route = (ev.src_pu, ev.src_pid, ev.dst_pu, ev.dst_pid, ev.key)
        known = self._routes.get(route)
        if known is None:
            if len(self._routes) >= MAX_ROUTES:
                self._routes.clear()
            known = self._routes[route] = self._route(ev)
        sender, receiver, meaning = known
        message = protocol.describe(ev.data, ev.key, meaning)
        pending = self._pending
        pending[ev.msg] = (sender, message)
        if len(pending) > MAX_PENDING:
            del pending[next(iter(pending))]
        self._add((ev.t, ev.seq, f"{sender} send → {receiver} {message}", INFO))

    def _route(self, ev: MsgSend) -> tuple[str, str, str | None]:
        """``(sender, receiver, meaning)`` of a sender, receiver and key (cached: they repeat)."""
        procs = self._procs
        src, dst = (ev.src_pu, ev.src_pid), (ev.dst_pu, ev.dst_pid)
        meaning = protocol.label(
            procs.names.get(src), procs.names.get(dst), ev.key, procs.relation(src, dst)
        )
        return procs.label(*src), procs.label(*dst), meaning

    def on_deliver(self, ev: MsgDeliver) -> None:
        """A message queued for its receiver."""
        known = self._pending.get(ev.msg)
        what = f"{known[1]} from {known[0]}" if known else f"msg {ev.msg}"
        who = self._labels.get((ev.pu, ev.pid)) or self._label(ev.pu, ev.pid)
        self._add((ev.t, ev.seq, f"{who} queued {what}", DEBUG))

    def on_receive(self, ev: MsgReceive) -> None:
        """The receiver took the message through ``wait``."""
        known = self._pending.pop(ev.msg, None)
        what = f"← {known[0]} {known[1]}" if known else f"msg {ev.msg}"
        who = self._labels.get((ev.pu, ev.pid)) or self._label(ev.pu, ev.pid)
        self._add((ev.t, ev.seq, f"{who} receive {what}", INFO))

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
