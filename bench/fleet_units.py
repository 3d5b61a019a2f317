"""The units bench_fleet.py times, in a module of their own.

A function of the script itself lives in ``__main__``, which Dask's workers cannot
import, so cloudpickle would ship its code and its classes by value with every
task: a cost the real commands (whose units are yamabico's own functions) never
pay. From this module they travel by reference, as the commands' units do.
"""

from __future__ import annotations

import functools
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from yamabico.cli.audits import audit_entry, audit_path
from yamabico.fuzz.slices import Slice, run_slice


@dataclass
class Timed:
    """A unit's result, the CPU time its worker spent on it, and which worker."""

    value: Any
    cpu_s: float
    worker: int = field(default_factory=os.getpid)


def timed_slice(piece: Slice) -> Timed:
    c0 = time.process_time()
    r = run_slice(piece)
    return Timed(r, time.process_time() - c0)


def timed_audit(path: Path) -> Timed:
    c0 = time.process_time()
    entry = audit_entry(functools.partial(audit_path, window_ms=1000, only=None), path)
    return Timed(entry.ok, time.process_time() - c0)
