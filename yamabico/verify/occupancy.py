"""Busy time of one processing unit and its busiest sliding window, exactly.

"The total of each process's occupation rate should be less than 100 % of the
time of the processor." A PU is *busy* while some process of it is running.
The checker tells this class when a busy period opens and closes (at instant
boundaries, so a switch from one process to another at one instant is no gap).

Discussion: the busy fraction of a window ``[a, a + W)`` is piecewise linear in
``a``; its maximum is reached with the window starting at a busy period's start
or ending at a busy period's end. Both kinds of candidate are evaluated as soon
as the log has passed their end, with ``C(x)``, the busy time before ``x``,
looked up by bisection in the busy periods of the last window. Memory is
bounded by the periods within one window, not by the length of the log.
"""

from __future__ import annotations

from bisect import bisect_right
from collections import deque
from typing import Any

_COMPACT = 4096  # drop this many stale periods at once


class Occupancy:
    """Busy periods of one PU and the busiest window of ``window_us`` seen so far."""

    __slots__ = (
        "busy",
        "cum",
        "ends",
        "head",
        "peak_busy",
        "peak_start",
        "pending",
        "reported",
        "since",
        "starts",
        "t0",
        "window",
    )

    def __init__(self, window_us: int, t0: int) -> None:
        self.window = window_us
        self.t0 = t0  # the start of the run [us]
        self.since: int | None = None  # start of the open busy period [us]
        self.reported = False  # the open period was already reported as >= one window
        self.busy = 0  # total busy time of closed periods [us]
        self.starts: list[int] = []
        self.ends: list[int] = []
        self.cum: list[int] = []  # busy time before starts[i]
        self.head = 0  # periods before head end more than a window ago
        # Window starts still waiting for the log to pass their end.
        self.pending: deque[int] = deque([t0])
        self.peak_busy = 0
        self.peak_start = t0

    def open(self, t: int) -> None:
        """A busy period starts at ``t``."""
        self._settle(t)
        self.since = t
        self.reported = False
        self.pending.append(t)

    def close(self, t: int) -> None:
        """The open busy period ends at ``t``."""
        start = self.since
        if start is None:
            return
        self.since = None
        self.starts.append(start)
        self.ends.append(t)
        self.cum.append(self.busy)
        self.busy += t - start
        a = t - self.window
        if a >= self.t0:
            self._candidate(a)
        self._settle(t)

    def finish(self, t_end: int) -> dict[str, Any]:
        """Close the run at ``t_end``; the busy total and the busiest window."""
        self.close(t_end)
        duration = t_end - self.t0
        if duration < self.window:
            # The run is shorter than one window: the run itself is the window.
            busy_peak, start, span = self.busy, self.t0, duration
        else:
            last = t_end - self.window
            for s in self.pending:
                self._candidate(min(s, last))
            self.pending.clear()
            busy_peak, start, span = self.peak_busy, self.peak_start, self.window
        return {
            "busy_us": self.busy,
            "duration_us": duration,
            "busy_fraction": self.busy / duration if duration > 0 else 0.0,
            "peak_window": {
                "start_us": start,
                "end_us": start + span,
                "busy_us": busy_peak,
                "fraction": busy_peak / span if span > 0 else 0.0,
            },
        }

    def _settle(self, known: int) -> None:
        """Evaluate the windows that end by ``known``; forget periods out of reach."""
        pending, w = self.pending, self.window
        while pending and pending[0] + w <= known:
            self._candidate(pending.popleft())
        limit = known - w
        ends, head = self.ends, self.head
        while head < len(ends) and ends[head] <= limit:
            head += 1
        if head > _COMPACT:
            del self.starts[:head], self.ends[:head], self.cum[:head]
            head = 0
        self.head = head

    def _candidate(self, a: int) -> None:
        """The window ``[a, a + W)``: ``C(a + W) - C(a)``, ``C`` as ``_before`` says, written
        out here (twice a busy period, the occupancy rule's hot path)."""
        head, starts, ends, cum = self.head, self.starts, self.ends, self.cum
        before = cum[head] if head < len(cum) else self.busy  # C(x) for x before period head
        b = a + self.window
        i = bisect_right(starts, b, head) - 1
        if i < head:
            busy = before
        else:
            end = ends[i]
            busy = cum[i] + (b if b < end else end) - starts[i]
        i = bisect_right(starts, a, head) - 1
        if i < head:
            busy -= before
        else:
            end = ends[i]
            busy -= cum[i] + (a if a < end else end) - starts[i]
        if busy > self.peak_busy:
            self.peak_busy = busy
            self.peak_start = a

    def _before(self, x: int) -> int:
        """Busy time of closed periods before ``x`` (``x`` no earlier than a window ago)."""
        head = self.head
        i = bisect_right(self.starts, x, head) - 1
        if i < head:
            return self.cum[head] if head < len(self.cum) else self.busy
        return self.cum[i] + min(x, self.ends[i]) - self.starts[i]
