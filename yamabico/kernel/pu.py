"""A processing unit: its processes, the dispatcher's ready list and its buffer pool.

"If there exists more than one active process, the highest priority one is
selected to be in running state by the dispatcher routine in RCS." Equal
priorities run in the order they became active. There is no time slicing: "task
switching at a definite time slice is not necessary and is even harmful."
"""

from __future__ import annotations

import heapq
from typing import Any

from yamabico.kernel.costs import CostModel
from yamabico.kernel.device import DeviceHandler
from yamabico.kernel.link import Direction
from yamabico.kernel.pool import BufferPool
from yamabico.kernel.process import Process
from yamabico.trace.events import ACTIVE


class ProcessingUnit:
    """One PU: processes by pid, the running one, the active ones by priority."""

    __slots__ = (
        "backlog",
        "blocked_links",
        "burst",
        "busy_us",
        "costs",
        "devices",
        "links",
        "name",
        "pool",
        "procs",
        "ready",
        "run_start",
        "running",
    )

    def __init__(self, name: str, pool_bytes: int, costs: CostModel) -> None:
        self.name = name
        self.costs = costs
        self.pool = BufferPool(pool_bytes)
        self.procs: dict[int, Process] = {}
        # Invariant: at most one running process per PU ("the cpu is executing this process").
        self.running: Process | None = None
        # Heap of (-priority, act_seq, pid); stale entries are skipped (lazy deletion).
        self.ready: list[tuple[int, int, int]] = []
        self.links: dict[str, Direction] = {}  # destination PU -> outgoing direction
        self.devices: dict[str, DeviceHandler] = {}
        # Messages that arrived while the pool was full, in arrival order: RCS messages
        # (pid, data) and link directions holding a message for this PU.
        self.backlog: list[tuple[int, bytes]] = []
        self.blocked_links: list[Direction] = []
        self.busy_us = 0  # total time some process was running [us]
        self.run_start = 0  # when the running process was dispatched [us]
        # What the fast path's bursts read of this PU, built at the first (kernel/burst.py).
        self.burst: tuple[Any, ...] | None = None

    def push_ready(self, proc: Process) -> None:
        """Enter ``proc`` (now active) in the ready list."""
        heapq.heappush(self.ready, (-proc.priority, proc.act_seq, proc.pid))

    def top_ready(self) -> Process | None:
        """The highest-priority active process, or None."""
        ready = self.ready
        while ready:
            _, act_seq, pid = ready[0]
            proc = self.procs[pid]
            if proc.state == ACTIVE and proc.act_seq == act_seq and not proc.faulted:
                return proc
            heapq.heappop(ready)
        return None

    def pop_ready(self) -> None:
        """Remove the entry ``top_ready`` returned."""
        heapq.heappop(self.ready)
