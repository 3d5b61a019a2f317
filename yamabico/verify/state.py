"""What the verifier remembers while it streams a log: one record per process,
per processing unit, per open message and per held buffer (and the ids used so
far, as runs: :mod:`yamabico.verify.ids`).

Discussion: memory is bounded by the machine (processes, sender/receiver pairs)
and by what is *open* at a moment (messages not yet received, buffers not yet
freed), never by the length of the log. A message is dropped from the open
table when it is received; its record lives on only as long as one of its
buffers is held.
"""

from __future__ import annotations

from typing import Final

from yamabico.trace.events import Address
from yamabico.verify.occupancy import Occupancy

#: The tracked state of a process that faulted: it is out of the state machine.
FAULTED: Final = "faulted"

# Phases of a message, in the order the kernel moves it.
SENT: Final = 0  # msg_send seen
ON_WIRE: Final = 1  # link_tx seen (inter-PU only)
CARRIED: Final = 2  # link_rx seen (inter-PU only)
QUEUED: Final = 3  # msg_deliver seen
RECEIVED: Final = 4  # msg_receive seen: its receiver is processing it
PROCESSED: Final = 5  # the receiver has called wait again

PHASE_NAMES: Final = ("sent", "on the wire", "carried", "queued", "received", "processed")


class ProcState:
    """One declared process, as the log shows it."""

    __slots__ = (
        "children",
        "current",
        "known",
        "left_running_t",
        "name",
        "pid",
        "priority",
        "pu",
        "queued",
        "run_us",
        "seq",
        "servers",
        "state",
        "wait_svc_t",
    )

    def __init__(
        self,
        pu: str,
        pid: int,
        name: str,
        priority: int,
        seq: int,
        children: list[Address],
        servers: list[Address],
    ) -> None:
        self.pu = pu
        self.pid = pid
        self.name = name
        self.priority = priority
        self.seq = seq  # of its proc event
        self.children = children
        self.servers = servers
        # Invariant: None until its boot transition, then running/active/wait, or FAULTED.
        self.state: str | None = None
        self.left_running_t = -1  # when it last stopped running [us]
        self.wait_svc_t = -1  # when it issued a wait SVC not yet answered [us]; -1: none
        self.queued = 0  # messages delivered to it and not yet received
        self.current: MsgState | None = None  # the message it is processing
        # Addresses it may send to: children, servers, and senders it has heard from.
        self.known: set[Address] = set(children) | set(servers)
        self.run_us = 0  # running time [us], for its occupation rate


class PUState:
    """One processing unit: its processes and its dispatcher's state."""

    __slots__ = (
        "active",
        "booted",
        "boundary_proc",
        "boundary_since",
        "dirty",
        "last_seq",
        "name",
        "occupancy",
        "others",
        "procs",
        "running",
    )

    def __init__(self, name: str, occupancy: Occupancy) -> None:
        self.name = name
        self.procs: dict[int, ProcState] = {}
        self.running: ProcState | None = None
        # Processes that still run by the log although another was dispatched after them
        # (a single-running violation): empty in every log that keeps the rule.
        self.others: list[ProcState] = []
        self.active: dict[int, ProcState] = {}  # pid -> process, in the order they became active
        self.booted = False  # a non-boot event has happened on this PU
        self.dirty = False  # its dispatcher state changed at the current instant
        self.last_seq = 0  # the last state/fault event on it at the current instant
        # Who was running when virtual time last advanced, and since when [us].
        self.boundary_proc: ProcState | None = None
        self.boundary_since = 0
        self.occupancy = occupancy


class Pair:
    """FIFO bookkeeping for one sender -> receiver pair: the next index expected."""

    __slots__ = ("delivered", "received", "sent")

    def __init__(self) -> None:
        self.sent = 0
        self.delivered = 0
        self.received = 0


class MsgState:
    """One message from its send until it is received (longer while a buffer holds it)."""

    __slots__ = (
        "carried",
        "dst_pid",
        "dst_pu",
        "index",
        "msg",
        "pair",
        "phase",
        "rcv_pid",
        "rcv_pu",
        "remote",
        "send_seq",
        "send_t",
        "src_buf",
        "src_pid",
        "src_pu",
        "t",
    )

    def __init__(
        self,
        msg: int,
        src_pu: str,
        src_pid: int,
        dst_pu: str,
        dst_pid: int,
        seq: int,
        t: int,
        pair: Pair,
        src_buf: int,
    ) -> None:
        self.msg = msg
        self.src_pu = src_pu
        self.src_pid = src_pid
        self.dst_pu = dst_pu
        self.dst_pid = dst_pid
        # Its receiver: the addressee until a delivery names another (the log is believed).
        self.rcv_pu = dst_pu
        self.rcv_pid = dst_pid
        self.remote = src_pu != dst_pu
        self.carried = False  # a link_rx carried it (inter-PU only)
        self.src_buf = src_buf  # the buffer its msg_send names
        self.send_seq = seq
        self.send_t = t
        self.t = t  # when its phase last changed [us]
        self.phase = SENT
        self.pair = pair
        self.index = pair.sent  # its place in the pair's FIFO
        pair.sent += 1


class BufState:
    """One buffer taken from a PU's pool and not yet returned."""

    __slots__ = ("buf", "is_dst", "is_src", "message", "msg", "pu", "seq", "t")

    def __init__(self, buf: int, pu: str, msg: int, seq: int, t: int) -> None:
        self.buf = buf
        self.pu = pu
        self.msg = msg  # the message id its buf_alloc names
        self.seq = seq
        self.t = t
        self.message: MsgState | None = None  # set when a msg_send or msg_deliver uses it
        self.is_src = False  # the message was sent from it
        self.is_dst = False  # the message was queued in it
