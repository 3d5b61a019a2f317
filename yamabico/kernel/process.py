"""Processes and their descriptors.

"Each process has a distinct process identifier pid, whose length is one byte."
"Each process has a unique working area which contains a process descriptor
which is under supervision of the concurrent process monitor." A process runs a
*program*: a generator function that yields SVCs. Programs are re-entrant, as
OS-9 memory modules were: one program may back several processes, each with its
own :class:`Context` and its own generator.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Generator, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, TypeAlias

from yamabico.kernel.svc import SVC
from yamabico.trace.events import ACTIVE, Address

if TYPE_CHECKING:
    from yamabico.kernel.pu import ProcessingUnit

#: A process program: called once with its context, it yields SVCs forever.
Program: TypeAlias = Callable[["Context"], Generator[SVC, Any, None]]


@dataclass(frozen=True, slots=True)
class Context:
    """What a process knows about itself before it runs (read-only).

    "A parent always knows its children's process id (pid), but a child does not
    know or need not know its parent's name beforehand": ``children`` and
    ``servers`` are declared; a parent's address arrives with its message.
    """

    pu: str
    pid: int
    name: str
    priority: int
    children: tuple[Address, ...] = ()
    servers: tuple[Address, ...] = ()
    params: Mapping[str, Any] = field(default_factory=lambda: MappingProxyType({}))

    @property
    def address(self) -> Address:
        """This process's own address ``(pu, pid)``."""
        return (self.pu, self.pid)


#: One queued message: (msg id, sender, data, buffer id on the receiver's PU).
Queued: TypeAlias = tuple[int, Address, bytes, int]


class Process:
    """A process descriptor, owned by the kernel; programs never see it."""

    __slots__ = (
        "act_seq",
        "address",
        "busy_end",
        "busy_n",
        "busy_us",
        "ctx",
        "current_buf",
        "faulted",
        "gen",
        "hot",
        "pending",
        "pid",
        "priority",
        "program_name",
        "queue",
        "receiving",
        "remaining_us",
        "resume",
        "state",
        "token",
        "unit",
    )

    def __init__(self, ctx: Context, program: Program, unit: ProcessingUnit) -> None:
        self.ctx = ctx
        self.unit = unit  # the PU it runs on
        self.pid = ctx.pid
        self.address = ctx.address
        self.priority = ctx.priority
        self.program_name = getattr(program, "__qualname__", repr(program))
        self.gen: Generator[SVC, Any, None] = program(ctx)
        # What a burst reads of the process it switches to, in one load (kernel/burst.py).
        self.hot: tuple[int, Callable[[Any], Any], Address] = (
            self.pid,
            self.gen.send,
            self.address,
        )
        # Invariant: state is one of the paper's three; it changes only with a `state` event.
        self.state: str = ACTIVE
        self.queue: deque[Queued] = deque()
        # Invariant: current_buf is the buffer of the message last returned by Wait, held
        # until the next Wait ("freed after the message is processed by the receiver").
        self.current_buf: int | None = None
        self.pending: SVC | None = None  # the SVC whose cost is being paid
        self.resume: Any = None  # the value to send into the generator next
        self.receiving = False  # blocked in Wait: take the queue head when dispatched
        self.remaining_us = 0  # CPU time still owed before `pending` takes effect
        self.busy_end: int | None = None  # when the current busy period ends [us]
        self.busy_n = 0  # the heap insertion number of that end
        self.token = 0  # invalidates a scheduled busy end after a preemption
        self.act_seq = 0  # order of becoming active, for equal priorities
        self.busy_us = 0  # total running time [us], for occupancy
        self.faulted = False
