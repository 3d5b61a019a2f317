"""Declared nondeterminism and faults of a scenario: ranges, ``[faults]``, ``[explore]``.

A scenario may leave choices open, for ``yamabico explore`` to take: a link's
``per_msg_us = [lo, hi]``, the sonar's ``echo_delay_us = [lo, hi]`` and the faults of
``[faults]`` (docs/scenarios.md). Each is a choice point of the kernel's chooser
(``yamabico.kernel.choice``) whose option 0 is what a plain run does: the lower
bound, no delay, no fault. So ``yamabico record`` of such a scenario runs as if
nothing were declared; ``explore`` takes the other options, each fault with its
probability ``p`` in random runs. ``[explore] schedule`` (written by ``explore``
into a counterexample) replays a schedule: ``[[position, option], ...]``.
"""

from __future__ import annotations

from collections.abc import Generator, Mapping
from dataclasses import dataclass, field
from typing import Any

from yamabico.sim.tomlcheck import Checker, Key, kind

FAULT_TABLES: dict[str, tuple[str, ...]] = {
    "faults": ("sonar", "links", "pus", "processes", "pools"),
    "sonar": ("no_echo", "wrong_range", "wrong_factor"),
    "link": ("stall_us", "p"),
    "pu": ("halt_s", "p"),
    "process": ("svc", "p"),
    "pool": ("pool_bytes", "p"),
    "explore": ("schedule",),
}


@dataclass(frozen=True, slots=True)
class SonarFaults:
    """Per reading: no echo with probability ``no_echo``; a wrong range (the true one
    times ``wrong_factor``: a ghost echo) with probability ``wrong_range``."""

    no_echo: float = 0.0
    wrong_range: float = 0.0
    wrong_factor: float = 0.5


@dataclass(frozen=True, slots=True)
class Faults:
    """The ``[faults]`` table: what may go wrong, with each fault's probability."""

    sonar: SonarFaults = SonarFaults()
    link_stalls: Mapping[str, tuple[int, float]] = field(default_factory=dict)  # us, p
    pu_halts: Mapping[str, tuple[int, float]] = field(default_factory=dict)  # at us, p
    process_faults: Mapping[str, tuple[int, float]] = field(default_factory=dict)  # n-th SVC, p
    small_pools: Mapping[str, tuple[int, float]] = field(default_factory=dict)  # bytes, p

    @property
    def any(self) -> bool:
        """Whether any fault is declared."""
        s = self.sonar
        return bool(
            s.no_echo or s.wrong_range or self.link_stalls or self.pu_halts
            or self.process_faults or self.small_pools
        )  # fmt: skip


def span(c: Checker, value: Any, key: Key, lo: int, hi: int) -> tuple[int, int]:
    """A whole number or a range ``[lo, hi]`` of whole numbers: ``(lo, hi)``."""
    if isinstance(value, list):
        if len(value) != 2:
            raise c.fail(key, f"must be a whole number or a range [lo, hi], not {kind(value)}")
        a = c.integer(value[0], (*key, 0), lo, hi)
        b = c.integer(value[1], (*key, 1), lo, hi)
        if b < a:
            raise c.fail(key, f"a range [lo, hi] needs lo <= hi, not [{a}, {b}]")
        return a, b
    n = c.integer(value, key, lo, hi)
    return n, n


def _p(c: Checker, t: dict[str, Any], key: Key) -> float:
    p = c.number(t.get("p", 0.0), (*key, "p"), nonneg=True)
    if p > 1:
        raise c.fail((*key, "p"), f"a probability must be 0..1, not {p}")
    return p


def _named(c: Checker, t: Any, key: Key, table: str, known: tuple[str, ...]) -> dict[str, Any]:
    given = c.table(t, key, known)
    return {name: c.table(v, (*key, name), FAULT_TABLES[table]) for name, v in given.items()}


def faults_table(
    c: Checker, raw: Any, pus: tuple[str, ...], links: tuple[str, ...], procs: tuple[str, ...]
) -> Faults:
    """Check and read ``[faults]``."""
    f = c.table(raw, ("faults",), FAULT_TABLES["faults"])
    s = c.table(f.get("sonar", {}), ("faults", "sonar"), FAULT_TABLES["sonar"])
    sonar = SonarFaults(
        no_echo=_p(c, {"p": s.get("no_echo", 0.0)}, ("faults", "sonar", "no_echo")),
        wrong_range=_p(c, {"p": s.get("wrong_range", 0.0)}, ("faults", "sonar", "wrong_range")),
        wrong_factor=c.number(
            s.get("wrong_factor", 0.5), ("faults", "sonar", "wrong_factor"), nonneg=True
        ),
    )
    out: dict[str, dict[str, tuple[int, float]]] = {}
    specs = (
        ("links", "link", links, "stall_us", 1, 10**9, 1),
        ("pus", "pu", pus, "halt_s", 0, 10**6, 1_000_000),
        ("processes", "process", procs, "svc", 1, 10**9, 1),
        ("pools", "pool", pus, "pool_bytes", 0, 1 << 20, 1),
    )
    for table, what, known, need, lo, hi, scale in specs:
        got: dict[str, tuple[int, float]] = {}
        for name, t in _named(c, f.get(table, {}), ("faults", table), what, known).items():
            key: Key = ("faults", table, name)
            if need not in t:
                raise c.fail(key, f"missing {need}")
            if scale == 1:
                amount = c.integer(t[need], (*key, need), lo, hi)
            else:
                amount = round(c.number(t[need], (*key, need), nonneg=True) * scale)
            got[name] = (amount, _p(c, t, key))
        out[table] = got
    return Faults(sonar, out["links"], out["pus"], out["processes"], out["pools"])


def schedule_table(c: Checker, raw: Any) -> tuple[tuple[int, int], ...]:
    """Check and read ``[explore] schedule = [[position, option], ...]``."""
    t = c.table(raw, ("explore",), FAULT_TABLES["explore"])
    rows = t.get("schedule", [])
    if not isinstance(rows, list):
        raise c.fail(("explore", "schedule"), "must be an array of [position, option]")
    out: list[tuple[int, int]] = []
    for i, row in enumerate(rows):
        key: Key = ("explore", "schedule", i)
        if not isinstance(row, list) or len(row) != 2:
            raise c.fail(key, "must be [position, option]")
        pos = c.integer(row[0], (*key, 0), 0, 10**9)
        if out and pos <= out[-1][0]:
            raise c.fail(key, "positions must increase")
        out.append((pos, c.integer(row[1], (*key, 1), 1, 255)))
    return tuple(out)


#: How every injected fault's error starts (the explorer tells them from findings by it).
INJECTED_PREFIX = "injected fault"


class InjectedFault(Exception):
    """Raised inside a process by ``[faults.processes]``: a crash the scenario asked for."""


def faulting_at(program: Any, n: int, ask: Any) -> Any:
    """``program`` that crashes at its ``n``-th SVC when ``ask()`` says so."""

    def wrapped(ctx: Any) -> Generator[Any, Any, None]:
        gen = program(ctx)
        count = 0
        value: Any = None
        while True:
            try:
                svc = gen.send(value)
            except StopIteration:
                return
            count += 1
            if count == n and ask():
                gen.close()
                raise InjectedFault(f"{INJECTED_PREFIX} at its SVC number {n}")
            value = yield svc

    wrapped.__name__ = getattr(program, "__name__", "program")
    wrapped.__qualname__ = getattr(program, "__qualname__", wrapped.__name__)
    return wrapped
