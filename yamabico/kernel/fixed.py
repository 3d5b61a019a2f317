"""What a burst reads of its PU and machine that is fixed after boot.

Discussion: a burst (``kernel/burst.py``) starts at nearly every busy end of a
multi-PU run and reads two dozen things of its PU and machine that never change
once the machine has booted (costs, the pool, the ready list, the heap, ...).
:func:`constants` gathers them once per PU in one tuple, which the burst unpacks
at entry; :func:`send_costs` is the table of a ``Send``'s cost by size.
"""

from __future__ import annotations

import functools
from typing import TYPE_CHECKING, Any

from yamabico.kernel import calls
from yamabico.kernel.pu import ProcessingUnit

if TYPE_CHECKING:
    from yamabico.kernel.machine import Machine


def send_costs(send_us: int, per_byte_us: int) -> tuple[int, ...]:
    """The cost of a ``Send`` of each size, 0..255 bytes [us]: built once per pair of
    int costs (every run of an exploration builds its machine again)."""
    if type(send_us) is int and type(per_byte_us) is int:
        return _send_costs(send_us, per_byte_us)
    return tuple(send_us + per_byte_us * size for size in range(calls.MAX_LEN + 1))


@functools.lru_cache(maxsize=64)
def _send_costs(send_us: int, per_byte_us: int) -> tuple[int, ...]:
    return tuple(send_us + per_byte_us * size for size in range(calls.MAX_LEN + 1))


def constants(m: Machine, pu: ProcessingUnit) -> tuple[Any, ...]:
    """What a burst on ``pu`` reads and never changes after boot, as one tuple (cached).

    A burst starts at nearly every busy end of a multi-PU run: unpacking one tuple
    is cheaper than two dozen attribute loads. With them: each size's ``Send``
    cost, and which pid of this PU each process's own address object stands for
    (-1: another PU's), so that a reply to ``msg.sender`` is resolved by identity.
    """
    consts = pu.burst
    if consts is None:
        costs = pu.costs
        pool = pu.pool
        consts = pu.burst = (
            pu.name,
            costs.wait_us,
            costs.compute_us,
            costs.alarm_us,
            costs.switch_us,
            pool,
            pool.held,
            pool.capacity,
            pu.procs,
            pu.ready,
            pu.backlog,
            pu.blocked_links,
            pu.links,
            m.pus,
            send_costs(costs.send_us, costs.send_per_byte_us),
            {
                id(other.address): (other.pid if unit is pu else -1)
                for unit in m.pus.values()
                for other in unit.procs.values()
            },
            m._heap,
            m._dirty,
            m._handlers,
            m._busy_action,
            m._trace,
            m._flush_at,
        )
    return consts
