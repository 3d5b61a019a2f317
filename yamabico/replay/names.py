"""The process table of a replay: names, entity paths and the parent→child relation.

Built from the trace's ``proc`` events only, like everything the replay shows.
"A parent always knows its children's process id (pid)": ``proc.children`` and
``proc.servers`` are kept so that a message can be named by who sent it to whom
(see :mod:`yamabico.replay.protocol`).
"""

from __future__ import annotations

from typing import Final

import rerun as rr

from yamabico.replay.protocol import FROM_CHILD, FROM_OTHER, FROM_SERVER
from yamabico.trace.events import Address, Proc

#: The name shown for pid 0: RCS itself (job commands, alarms, device interrupts).
RCS_NAME: Final = "RCS"


class ProcessTable:
    """Who is who on the machine, as declared by the ``proc`` events of the trace."""

    __slots__ = (
        "_entity",
        "_taken",
        "children",
        "labels",
        "names",
        "priorities",
        "pus",
        "servers",
    )

    def __init__(self) -> None:
        self.names: dict[Address, str] = {}
        self.priorities: dict[Address, int] = {}
        self.children: dict[Address, tuple[Address, ...]] = {}
        self.servers: dict[Address, tuple[Address, ...]] = {}
        self.pus: list[str] = []  # in order of first appearance
        #: ``pu/NAME`` by address, filled as they are asked for (see :meth:`label`).
        self.labels: dict[Address, str] = {}
        self._entity: dict[Address, str] = {}
        self._taken: set[tuple[str, str]] = set()

    def add(self, ev: Proc) -> None:
        """Declare the process of a ``proc`` event (a repeated pid keeps its first name)."""
        address = (ev.pu, ev.pid)
        self.see_pu(ev.pu)
        if address in self.names:
            return
        self.names[address] = ev.name
        self.priorities[address] = ev.priority
        self.children[address] = tuple((str(p), int(i)) for p, i in ev.children)
        self.servers[address] = tuple((str(p), int(i)) for p, i in ev.servers)
        part = ev.name or f"pid{ev.pid}"
        if (ev.pu, part) in self._taken:  # two processes of one name on a PU
            part = f"{part}-{ev.pid}"
        self._taken.add((ev.pu, part))
        self._entity[address] = f"/rcs/{_part(ev.pu)}/{_part(part)}"
        self.labels.pop(address, None)

    def see_pu(self, pu: str) -> None:
        """Note a PU (the first time it is seen)."""
        if pu not in self.pus:
            self.pus.append(pu)

    def label(self, pu: str, pid: int) -> str:
        """``pu/NAME`` as the log lines write it: ``brain/WALW``, ``brain/RCS``, ``leg/#7``."""
        address = (pu, pid)
        text = self.labels.get(address)
        if text is None:
            name = self.names.get(address)
            if name is None:
                name = RCS_NAME if pid == 0 else f"#{pid}"
            text = f"{pu}/{name}"
            self.labels[address] = text
        return text

    def entity(self, pu: str, pid: int) -> str:
        """The entity path of the process's subtree: ``/rcs/<pu>/<process>``."""
        address = (pu, pid)
        path = self._entity.get(address)
        if path is None:  # a pid no proc event declared: still give it a track
            path = f"/rcs/{_part(pu)}/{_part(f'pid{pid}')}"
            self._entity[address] = path
        return path

    def relation(self, sender: Address, receiver: Address) -> str:
        """Who ``sender`` is to ``receiver``: its child, one of its servers, or other."""
        if sender in self.children.get(receiver, ()):
            return FROM_CHILD
        if sender in self.servers.get(receiver, ()):
            return FROM_SERVER
        return FROM_OTHER


def _part(text: str) -> str:
    """One entity path part, escaped so that any name is a single part."""
    return str(rr.escape_entity_path_part(text))


def pu_entity(pu: str) -> str:
    """The entity path of a PU's subtree: ``/rcs/<pu>``."""
    return f"/rcs/{_part(pu)}"
