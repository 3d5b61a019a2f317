"""CPU costs of RCS operations, per processing unit.

The defaults are in the spirit of a 1 MHz MC6809 (one cycle is one microsecond):
an SVC is a software interrupt (SWI, 19 cycles to stack the registers), a fetch of
the parameter byte after it, a jump through the SVC table and the work itself,
then an RTI (15 cycles). The figures are estimates of that path, not measurements
of the 1983 ROM, which the paper does not give; ``docs/kernel.md`` discusses them.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class CostModel:
    """What each SVC costs in CPU time [us] before it takes effect."""

    wait_us: int = 60  # SWI + free the last buffer + dequeue + RTI
    send_us: int = 80  # SWI + check the address + allocate a buffer + enqueue + RTI
    send_per_byte_us: int = 8  # copying the message into the buffer (LDD/STD, 2 bytes a loop)
    compute_us: int = 20  # overhead of the call itself, on top of the requested time
    alarm_us: int = 50  # SWI + insert into the timer list + RTI
    io_us: int = 100  # SWI + one exchange with a device register block + RTI
    switch_us: int = 30  # the dispatcher restoring a process: counted as that process's time

    def __post_init__(self) -> None:
        for name in self.__slots__:
            value = getattr(self, name)
            if not isinstance(value, int) or value < 0:
                raise ValueError(f"cost {name} must be a whole number of microseconds >= 0")
        if min(self.wait_us, self.send_us, self.compute_us, self.alarm_us, self.io_us) < 1:
            # Every SVC takes some time: it also guarantees a process cannot loop forever
            # at one instant of virtual time.
            raise ValueError("every SVC must cost at least 1 us")
