"""Devices: the robot's hardware as a PU's processes see it, through the ``Io`` SVC."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TypeAlias

from yamabico.kernel.svc import IoResult


@dataclass(frozen=True, slots=True)
class DeviceCall:
    """One ``Io`` exchange as the device sees it."""

    t_us: int  # virtual time of the exchange [us]
    pu: str
    pid: int  # the calling process
    data: bytes


#: A device answers each exchange at once; it may later post RCS messages itself.
DeviceHandler: TypeAlias = Callable[[DeviceCall], IoResult]
