"""Small helpers shared by the robot's programs (public kernel API only)."""

from __future__ import annotations

from yamabico.kernel import Context
from yamabico.trace.events import Address


def server(ctx: Context, pu: str) -> Address:
    """The address of the server this process knows on PU ``pu`` (declared beforehand)."""
    for address in ctx.servers:
        if address[0] == pu:
            return address
    raise LookupError(f"{ctx.name} declares no server on PU {pu!r}")


def child(ctx: Context, index: int) -> Address:
    """The ``index``-th declared child ("a parent always knows its children's pid")."""
    if index >= len(ctx.children):
        raise LookupError(f"{ctx.name} declares no child number {index}")
    return ctx.children[index]
