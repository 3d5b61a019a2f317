"""Bad SVCs get an error status in the trace; the process goes on."""

from __future__ import annotations

from collections.abc import Generator
from typing import Any

import pytest

from tests.kernel.helpers import idle, machine, statuses
from yamabico.kernel import SVC, Alarm, Compute, Context, Io, Send, Wait
from yamabico.trace.events import MsgSend


def one_call(call: Any) -> Any:
    def program(ctx: Context) -> Generator[SVC, Any, None]:
        result = yield call
        ctx.params["results"].append(result)
        # Still alive after the error: a good call goes through.
        ctx.params["results"].append((yield Compute(1)))
        while True:
            yield Wait()

    return program


@pytest.mark.parametrize(
    ("call", "svc", "status"),
    [
        (Send(2, bytes(256)), "send", "EINVAL"),  # "from 0 to 255"
        (Send(2, "text"), "send", "EINVAL"),  # type: ignore[arg-type]
        (Send("nowhere"), "send", "EINVAL"),  # type: ignore[arg-type]
        (Send(77, b"\x00"), "send", "ENOPROC"),
        (Send(("arm", 1), b"\x00"), "send", "ENOPROC"),
        (Send(1, b"\x00"), "send", "ESELF"),  # "can't wake up by itself"
        (Send(("brain", 1), b"\x00"), "send", "ESELF"),
        (Send(("island", 1), b"\x00"), "send", "ENOLINK"),
        (Compute(-5), "compute", "EINVAL"),
        (Alarm(-1), "alarm", "EINVAL"),
        (Alarm(10, bytes(300)), "alarm", "EINVAL"),
        (Io("camera", b""), "io", "ENODEV"),
    ],
)
def test_a_bad_svc_returns_its_error_status_and_the_process_goes_on(
    call: Any, svc: str, status: str
) -> None:
    m, sink = machine("brain", "island")
    results: list[Any] = []
    m.add_process("brain", 1, "CALLER", one_call(call), priority=1, params={"results": results})
    m.add_process("brain", 2, "OTHER", idle, priority=1)
    m.add_process("island", 1, "FAR", idle, priority=1)
    m.run(100_000)
    assert statuses(sink.events, svc)[0] == (1, svc, status)
    returned = results[0] if svc != "io" else results[0].status
    assert returned == status
    assert results[1] == "ok"
    assert not [e for e in sink.events if type(e).__name__ in ("MsgSend", "Fault")]


def test_an_exhausted_pool_returns_enobuf_and_nothing_is_sent() -> None:
    def flood(ctx: Context) -> Generator[SVC, Any, None]:
        for _ in range(3):
            ctx.params["results"].append((yield Send(2, bytes(100))))
        while True:
            yield Wait()

    m, sink = machine("brain", pool_bytes=220)  # room for two 100-byte messages (+4 each)
    results: list[str] = []
    m.add_process("brain", 1, "FLOOD", flood, priority=9, params={"results": results})
    m.add_process("brain", 2, "SLOW", idle, priority=1)
    m.run(100_000)
    assert results == ["ok", "ok", "ENOBUF"]
    assert [e.msg for e in sink.events if isinstance(e, MsgSend)] == [1, 2]
