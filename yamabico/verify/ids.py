"""The message and buffer ids a log has used, in memory that does not grow with the log.

"``msg`` unique within the run", "``buf`` unique within the run"
(``docs/trace-format.md``): an id used again after its message was received or its
buffer freed would make one message of two. Discussion: a set of every id ever
used grows with the log; the ids are kept instead as disjoint runs
``[start, end)`` of consecutive ids, merged as they meet. A kernel that hands ids
out in order (yamabico's does) needs one run whatever the length of the log;
ids out of order cost one run per gap.
"""

from __future__ import annotations

from bisect import bisect_right


class UsedIds:
    """The ids seen so far, as sorted disjoint runs of consecutive ids."""

    __slots__ = ("ends", "starts")

    def __init__(self) -> None:
        self.starts: list[int] = []
        self.ends: list[int] = []  # each run's end, exclusive; runs never touch

    def add(self, i: int) -> bool:
        """Note id ``i``; False if it was seen already."""
        ends = self.ends
        if ends and ends[-1] == i:  # the next id in order: the commonest case
            ends[-1] = i + 1
            return True
        starts = self.starts
        k = bisect_right(starts, i) - 1  # the last run starting at or before i
        if k >= 0 and i < ends[k]:
            return False
        left = k >= 0 and ends[k] == i
        right = k + 1 < len(starts) and starts[k + 1] == i + 1
        if left and right:  # i fills the gap between two runs
            ends[k] = ends[k + 1]
            del starts[k + 1], ends[k + 1]
        elif left:
            ends[k] = i + 1
        elif right:
            starts[k + 1] = i
        else:
            starts.insert(k + 1, i)
            ends.insert(k + 1, i + 1)
        return True

    def __len__(self) -> int:
        """How many runs are kept (the memory used)."""
        return len(self.starts)
