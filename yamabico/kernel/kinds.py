"""What a burst does with each SVC, and what it reads of its PU.

Discussion: a burst (``kernel/burst.py``) classifies an SVC once, when the program
yields it: its *kind* says which of the burst's written-out cases may carry it out
(what the SVC itself tells: its arguments' types and ranges; what the machine's
state decides is checked when it takes effect). :func:`classify` is that decision
for an SVC that was pending when the burst began; the burst's cost step makes the
same decision written out. :func:`constants` is what a burst reads of a PU and its
machine and never changes after boot, cached in one tuple per PU.
"""

from __future__ import annotations

import functools
from typing import TYPE_CHECKING, Any, Final

from yamabico.kernel import calls
from yamabico.kernel.pu import ProcessingUnit
from yamabico.kernel.svc import Alarm, Compute, Send, Wait

if TYPE_CHECKING:
    from yamabico.kernel.machine import Machine

_MAX_LEN: Final = calls.MAX_LEN


class _Marker:
    """A kind of pending step that is not an SVC type."""

    __slots__ = ("name",)

    def __init__(self, name: str) -> None:
        self.name = name

    def __repr__(self) -> str:
        return self.name


#: No SVC pending: the program is sent the value waiting for it (``Process.resume``).
RESUME: Final = _Marker("RESUME")
#: Not a common case: carried out through the machine's handler table.
OTHER: Final = _Marker("OTHER")
#: A ``Send`` to another PU (carried out here when a link joins them and it fits).
REMOTE: Final = _Marker("REMOTE")


def classify(svc: Any, pu_name: str, pid: int) -> tuple[Any, Any]:
    """What the burst does with the pending ``svc`` of process ``pid`` of ``pu_name``.

    Its kind: ``Compute``, ``Wait``, ``Send``, ``Alarm`` when it is a common case
    as far as the SVC itself tells (the arguments' types and ranges: what the
    machine's state decides is checked when it takes effect), ``RESUME`` for no
    SVC, ``REMOTE`` for a ``Send`` to ``(pu, pid)`` of another PU, else ``OTHER``;
    and for a ``Send``, the local pid it goes to (or that address). The burst's
    cost step decides the same, written out.
    """
    kind = type(svc)
    if svc is None:
        return RESUME, 0
    if kind is Wait:
        return Wait, 0
    if kind is Compute:
        us = svc.us
        return (Compute if type(us) is int and us >= 0 else OTHER), 0
    if kind is Send:
        dst = svc.dst
        data = svc.data
        if type(data) is not bytes or len(data) > _MAX_LEN:
            return OTHER, 0
        if type(dst) is int:
            return (Send, dst) if dst != pid else (OTHER, 0)
        if type(dst) is tuple and len(dst) == 2 and type(dst[0]) is str and type(dst[1]) is int:
            if dst[0] != pu_name:
                return REMOTE, dst
            if dst[1] != pid:
                return Send, dst[1]
        return OTHER, 0
    if kind is Alarm:
        us = svc.us
        data = svc.data
        if type(us) is int and us >= 0 and type(data) is bytes and len(data) <= _MAX_LEN:
            return Alarm, 0
    return OTHER, 0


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
