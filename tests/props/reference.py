"""An independent, all-in-memory reference checker for the differential test.

It knows the whole trace at once and states each pattern as a sentence over
lists (docs/properties.md), with no incremental state: first the scope's
intervals, then, in each, the violations' triggers and when each became known.
It shares no code with ``yamabico.props``.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Ev:
    sym: str
    t: int  # [us]


@dataclass(frozen=True)
class Scope:
    open_i: int  # index of the opening event (members come after it); -1: log start
    t0: int  # when it opened
    close_i: int | None  # index of the closing event, None: open at the end
    members: tuple[int, ...]


def scopes(evs: list[Ev], kind: str) -> list[Scope]:
    n = len(evs)
    if not evs:
        return []
    if kind in ("globally", "until"):
        close = (
            next((i for i, e in enumerate(evs) if e.sym == "q"), None) if kind == "until" else None
        )
        end = n if close is None else close
        return [Scope(-1, evs[0].t, close, tuple(range(0, end)))]
    out: list[Scope] = []
    i = 0
    while i < n:
        if evs[i].sym != "p":
            i += 1
            continue
        start = i
        close = None
        if kind == "after-until":
            close = next((j for j in range(start + 1, n) if evs[j].sym == "q"), None)
        end = n if close is None else close
        out.append(Scope(start, evs[start].t, close, tuple(range(start + 1, end))))
        if kind == "after" or close is None:
            break
        i = close  # the closing event may open the next scope
    return out


def violations(
    evs: list[Ev], t_end: int, scope_kind: str, pattern: str, a: str, b: str, within: int | None
) -> list[tuple[int, int]]:
    """(trigger index, time it became known) of every violation, sorted."""
    out: list[tuple[int, int]] = []
    for sc in scopes(evs, scope_kind):
        m = sc.members
        t_close = evs[sc.close_i].t if sc.close_i is not None else None
        if pattern == "absence":
            out += [
                (i, evs[i].t)
                for i in m
                if evs[i].sym == a and (within is None or evs[i].t - sc.t0 <= within)
            ]
        elif pattern == "response":
            for i in m:
                if evs[i].sym != a:
                    continue
                ok = any(
                    evs[j].sym == b and (within is None or evs[j].t - evs[i].t <= within)
                    for j in m
                    if j > i
                )
                if ok:
                    continue
                deadline = None if within is None else evs[i].t + within
                limit = t_close if t_close is not None else t_end
                if deadline is not None and deadline < limit:
                    out.append((i, deadline))
                elif t_close is not None:
                    out.append((i, t_close))
                elif deadline is None:
                    out.append((i, t_end))
        elif pattern in ("precedence", "prevention"):
            # precedence: b requires a; prevention: a forbids b
            for i in m:
                if evs[i].sym != b:
                    continue
                earlier = any(
                    evs[j].sym == a and (within is None or evs[i].t - evs[j].t <= within)
                    for j in m
                    if j < i
                )
                if earlier == (pattern == "prevention"):
                    out.append((i, evs[i].t))
    return sorted(out)
