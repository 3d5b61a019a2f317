"""The RCS kernel: a deterministic model of the Yamabico 9 concurrent process monitor.

Write a process program as a generator function that yields SVCs::

    from yamabico.kernel import Machine, Send, Wait

    def pong(ctx):
        while True:
            msg = yield Wait()          # msg.sender is register A: who called us
            yield Send(msg.sender, b"\\x00")

The kernel knows nothing of files, Rerun or the world: it hands its events to a
sink (``yamabico.trace``).
"""

from __future__ import annotations

from yamabico.kernel.choice import Choice, Chooser, DefaultChooser
from yamabico.kernel.costs import CostModel
from yamabico.kernel.device import DeviceCall, DeviceHandler
from yamabico.kernel.machine import Machine
from yamabico.kernel.process import Context, Program
from yamabico.kernel.svc import SVC, Alarm, Compute, Dest, Io, IoResult, Message, Send, Wait

__all__ = [
    "SVC",
    "Alarm",
    "Choice",
    "Chooser",
    "Compute",
    "Context",
    "CostModel",
    "DefaultChooser",
    "Dest",
    "DeviceCall",
    "DeviceHandler",
    "Io",
    "IoResult",
    "Machine",
    "Message",
    "Program",
    "Send",
    "Wait",
]
