"""Scale-out: units of work run serially, on local processes, or on a cluster.

One seam for every campaign: a command hands an :class:`Engine` a picklable
function and its units, and reads the results back *in the units' order*, so a
run with N workers prints and writes exactly what a run with one would. No
command knows which engine runs it. See docs/fleet.md.
"""

from __future__ import annotations

from yamabico.fleet.engine import Engine, ProcessEngine, SerialEngine, default_workers, open_engine

__all__ = ["Engine", "ProcessEngine", "SerialEngine", "default_workers", "open_engine"]
