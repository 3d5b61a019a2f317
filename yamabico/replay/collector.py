"""Pausing the cyclic garbage collector during a pass over a log."""

from __future__ import annotations

import gc
from collections.abc import Iterator
from contextlib import contextmanager


@contextmanager
def paused() -> Iterator[None]:
    """Pause the cyclic garbage collector; it is as it was afterwards.

    A pass allocates millions of small objects (events, rows) that hold no
    reference cycles; with the collector on, its collections walk every object
    still alive, again and again: a third of the replay's pass, and about 4 % of
    the audit's (``bench/bench_replay.py``). What a pass leaves in cycles is
    collected once the collector runs again.
    """
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()
