"""Hand-written traces for the property tests: each event a ``fault`` whose ``error``
names it (``a``, ``b``, ``p``, ``q``), so patterns and scopes read as letters."""

from __future__ import annotations

from yamabico.trace.events import Event, Fault, RunEnd


def ev(sym: str) -> str:
    """The event ``sym`` in the property language."""
    return f'fault {{error = "{sym}"}}'


A, B, P, Q = ev("a"), ev("b"), ev("p"), ev("q")

#: Each scope, as written before the pattern.
SCOPES = {
    "globally": "globally",
    "after": f"after {P}",
    "until": f"until {Q}",
    "after-until": f"after {P} until {Q}",
}


def trace(text: str, *, end_ms: float | None = None, complete: bool = True) -> list[Event]:
    """``"a@0 b@10"``: event ``a`` at 0 ms, ``b`` at 10 ms (seq 0, 1, ...), then
    ``run_end`` at ``end_ms`` (default: the last event's time) unless not ``complete``."""
    out: list[Event] = []
    for seq, item in enumerate(text.split()):
        sym, at = item.split("@")
        out.append(Fault(seq=seq, t=round(float(at) * 1000), pu="brain", pid=1, error=sym))
    if complete:
        t_end = round(end_ms * 1000) if end_ms is not None else (out[-1].t if out else 0)
        out.append(RunEnd(seq=len(out), t=t_end, pu="brain", reason="duration", t_end=t_end))
    return out
