"""Streaming statistics with flat memory: a maximum with its witness, an exact p99.

Discussion: the 99th percentile of ``n`` values is the ``k``-th largest, with
``k = n - ceil(0.99 n) + 1``, so it is exact to keep only the largest ``n // 100 + 1``
values in a min-heap. Memory grows by one integer per hundred samples, not per
sample: flat in practice (a million jobs keep ten thousand integers).
"""

from __future__ import annotations

import heapq
import math
from collections import deque

P99 = 0.99
_UNSEEN = 1 << 62  # a window not seen yet [us]: longer than any run


class Top:
    """The largest values seen, enough of them to give the exact p99 at any time."""

    __slots__ = ("heap", "n")

    def __init__(self) -> None:
        self.n = 0
        self.heap: list[int] = []  # min-heap of the largest values

    def add(self, value: int) -> None:
        """Count one sample."""
        self.n += 1
        keep = self.n // 100 + 1
        heap = self.heap
        if len(heap) < keep:
            heapq.heappush(heap, value)
        elif value > heap[0]:
            heapq.heapreplace(heap, value)

    def quantile(self, q: float = P99) -> int | None:
        """The nearest-rank ``q`` quantile (``q`` >= 0.99), or None before any sample."""
        if self.n == 0:
            return None
        rank = max(1, math.ceil(q * self.n))  # 1-based, ascending
        from_top = self.n - rank  # 0 = the largest
        ordered = sorted(self.heap, reverse=True)
        return ordered[min(from_top, len(ordered) - 1)]


class Dmin:
    """The delta-min vector of a stream of release times [us].

    ``dmin[k]`` is the least time observed between a release and the ``k + 1``-th
    release after it (``dmin[0]``: the least gap between two releases, ``dmin[1]``
    between three, ...): the arrival model ``MinimumSeparationVector`` of pyRTA.
    """

    __slots__ = ("dmin", "last", "n", "where")

    def __init__(self, depth: int = 8) -> None:
        self.dmin = [_UNSEEN] * depth
        self.where = [0] * depth  # the seq of the release that closed each least window
        self.last: deque[int] = deque(maxlen=depth)
        self.n = 0

    def add(self, t_us: int, seq: int = 0) -> None:
        """Count one release at ``t_us`` (non-decreasing), event ``seq``."""
        self.n += 1
        dmin = self.dmin
        for k, earlier in enumerate(reversed(self.last)):
            gap = t_us - earlier
            if gap < dmin[k]:
                dmin[k] = gap
                self.where[k] = seq
        self.last.append(t_us)

    def vector(self) -> list[int]:
        """The observed part of the vector (windows that were seen at least once)."""
        out: list[int] = []
        for v in self.dmin:
            if v == _UNSEEN:
                break
            out.append(v)
        return out
