"""The SVC handlers: what each supervisor call does when it takes effect.

Discussion: ``perform`` is the one place an SVC is carried out; it looks the
handler up by ``type(svc)`` in a table. A bad SVC is the process's mistake, so
it returns an error status (recorded in the ``svc`` event) and the process goes
on; only a yield that is not an SVC at all is a fault (see ``Machine._advance``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any, Final

from yamabico.kernel import transport
from yamabico.kernel.costs import CostModel
from yamabico.kernel.device import DeviceCall
from yamabico.kernel.pu import ProcessingUnit
from yamabico.kernel.svc import Alarm, Compute, Io, IoResult, Send, Wait
from yamabico.trace.events import (
    EINVAL,
    ENOBUF,
    ENODEV,
    ENOLINK,
    ENOPROC,
    ESELF,
    OK,
    WAIT,
    Address,
)
from yamabico.trace.records import R_ALARM, R_COMPUTE, R_SEND, R_SEND_TO, R_SVC, R_WAIT

if TYPE_CHECKING:
    from yamabico.kernel.machine import Machine
    from yamabico.kernel.process import Process

MAX_LEN: Final = 255  # "The length of a message should be from 0 to 255."


class _Blocked:
    """The result of a ``Wait`` that found the queue empty."""

    def __repr__(self) -> str:
        return "BLOCKED"


BLOCKED: Final = _Blocked()


def cost(costs: CostModel, svc: object) -> int | None:
    """CPU time [us] ``svc`` takes before its effect; None when it is not an SVC."""
    kind = type(svc)
    if kind is Wait:
        return costs.wait_us
    if kind is Send:
        data = svc.data  # type: ignore[attr-defined]
        size = len(data) if isinstance(data, bytes | bytearray) else 0
        return costs.send_us + costs.send_per_byte_us * min(size, MAX_LEN)
    if kind is Compute:
        us = svc.us  # type: ignore[attr-defined]
        return costs.compute_us + (us if isinstance(us, int) and us > 0 else 0)
    if kind is Alarm:
        return costs.alarm_us
    if kind is Io:
        return costs.io_us
    return None


def perform(m: Machine, proc: Process, pu: ProcessingUnit, svc: Any) -> Any:
    """Carry out ``svc`` for the running ``proc``; returns its result or ``BLOCKED``.

    (The machine's hot loop looks ``HANDLERS`` up itself, to the same effect.)
    """
    return HANDLERS[type(svc)](m, proc, pu, svc)


def _record(
    m: Machine, pu: ProcessingUnit, proc: Process, name: str, args: dict[str, Any], status: str
) -> None:
    m.rec((R_SVC, m.now_us, pu.name, proc.pid, name, args, status))


def _wait(m: Machine, proc: Process, pu: ProcessingUnit, svc: Wait) -> Any:
    """Free the last message's buffer; return the next message or go to wait."""
    m.rec((R_WAIT, m.now_us, pu.name, proc.pid))
    if proc.current_buf is not None:
        transport.free_buffer(m, pu, proc.current_buf)
        proc.current_buf = None
    if proc.queue:
        return transport.receive(m, proc, pu)
    m.leave_running(proc, pu, WAIT, "wait")
    proc.receiving = True
    return BLOCKED


def _resolve(m: Machine, pu: ProcessingUnit, dst: object) -> Address | str:
    """The address ``dst`` names, or the error status why it cannot be reached."""
    if isinstance(dst, int) and not isinstance(dst, bool):
        address: Address = (pu.name, dst)
    elif (
        isinstance(dst, tuple | list)
        and len(dst) == 2
        and isinstance(dst[0], str)
        and isinstance(dst[1], int)
        and not isinstance(dst[1], bool)
    ):
        address = (dst[0], dst[1])
    else:
        return EINVAL
    target = m.pus.get(address[0])
    if target is None or address[1] not in target.procs:
        return ENOPROC
    if target is not pu and address[0] not in pu.links:
        return ENOLINK
    return address


def _dst_arg(dst: object) -> object:
    if isinstance(dst, int) or (isinstance(dst, tuple | list) and len(dst) == 2):
        return list(dst) if isinstance(dst, tuple | list) else dst
    return repr(dst)


def _send(m: Machine, proc: Process, pu: ProcessingUnit, svc: Send) -> str:
    """Send a message: "The length of a message should be from 0 to 255"."""
    data = svc.data
    src = proc.address
    target = _resolve(m, pu, svc.dst)
    if not isinstance(data, bytes | bytearray) or len(data) > MAX_LEN:
        status = EINVAL
    elif isinstance(target, str):
        status = target
    elif target == src:
        status = ESELF  # "can't wake up by itself"
    elif not pu.pool.fits(len(data)):
        status = ENOBUF
    else:
        status = OK
    size = len(data) if isinstance(data, bytes | bytearray) else None
    key = data[0] if isinstance(data, bytes | bytearray) and data else None
    if isinstance(target, str):
        m.rec((R_SEND, m.now_us, pu.name, proc.pid, _dst_arg(svc.dst), size, key, status))
    else:
        m.rec((R_SEND_TO, m.now_us, pu.name, proc.pid, target[0], target[1], size, key, status))
    if status != OK:
        return status
    assert not isinstance(target, str)  # status OK means resolved
    payload = bytes(data)
    if target[0] == pu.name:
        transport.send_local(m, pu, src, pu.procs[target[1]], payload)
    else:
        transport.send_remote(m, pu, src, target, payload)
    return OK


def _compute(m: Machine, proc: Process, pu: ProcessingUnit, svc: Compute) -> str:
    """The processor time has been used already (it was the SVC's cost)."""
    ok = isinstance(svc.us, int) and not isinstance(svc.us, bool) and svc.us >= 0
    status = OK if ok else EINVAL
    us_arg = svc.us if isinstance(svc.us, int) else repr(svc.us)
    m.rec((R_COMPUTE, m.now_us, pu.name, proc.pid, us_arg, status))
    return status


def _alarm(m: Machine, proc: Process, pu: ProcessingUnit, svc: Alarm) -> str:
    """RCS will send the caller ``data`` after ``us``: a cycle time without self-wake."""
    data = svc.data
    ok_us = isinstance(svc.us, int) and not isinstance(svc.us, bool) and svc.us >= 0
    ok_data = isinstance(data, bytes | bytearray) and len(data) <= MAX_LEN
    status = OK if ok_us and ok_data else EINVAL
    size = len(data) if isinstance(data, bytes | bytearray) else None
    us_arg = svc.us if isinstance(svc.us, int) else repr(svc.us)
    m.rec((R_ALARM, m.now_us, pu.name, proc.pid, us_arg, size, status))
    if status == OK:
        m.at(m.now_us + svc.us, transport.rcs_send, m, proc.ctx.address, bytes(data))
    return status


def _io(m: Machine, proc: Process, pu: ProcessingUnit, svc: Io) -> IoResult:
    """One exchange with a device of this PU."""
    handler = pu.devices.get(svc.device) if isinstance(svc.device, str) else None
    data = svc.data
    if handler is None:
        result = IoResult(ENODEV)
    elif not isinstance(data, bytes | bytearray) or len(data) > MAX_LEN:
        result = IoResult(EINVAL)
    else:
        m.flush()  # the device may write to the sink's other channels: events first
        result = handler(DeviceCall(m.now_us, pu.name, proc.pid, bytes(data)))
    size = len(data) if isinstance(data, bytes | bytearray) else None
    args = {"device": str(svc.device), "len": size, "reply": result.data.hex()}
    _record(m, pu, proc, "io", args, result.status)
    return result


HANDLERS: Final[dict[type, Callable[..., Any]]] = {
    Wait: _wait,
    Send: _send,
    Compute: _compute,
    Alarm: _alarm,
    Io: _io,
}
