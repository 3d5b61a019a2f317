"""Processes and the dispatcher: ``proc``, ``state``, ``svc`` and ``fault`` events.

Figure 4 of the paper, as the trace contract spells it: boot -> active,
active -> running (dispatch), running -> active (preempt), running -> wait
(wait), wait -> active (message). A ``fault`` takes a running process out of
the state machine for good (messages may still be queued for it).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Final

from yamabico.trace.events import ACTIVE, OK, RUNNING, WAIT, Fault, Proc, State, Svc
from yamabico.verify import invariants as inv
from yamabico.verify.state import FAULTED, PROCESSED, QUEUED, ProcState, PUState

if TYPE_CHECKING:
    from yamabico.verify.checker import Checker

#: (from, to) -> the one cause that edge may have.
EDGES: Final[dict[tuple[str | None, str], str]] = {
    (None, ACTIVE): "boot",
    (ACTIVE, RUNNING): "dispatch",
    (RUNNING, ACTIVE): "preempt",
    (RUNNING, WAIT): "wait",
    (WAIT, ACTIVE): "message",
}

#: How a log may spell the wait SVC (the paper's "wait" SVC).
WAIT_SVC_NAMES: Final = frozenset({"wait", "Wait", "WAIT"})


def who(p: ProcState) -> str:
    """``pid 3 (FLW)`` for sentences."""
    return f"pid {p.pid} ({p.name})"


def find(c: Checker, pu: str, pid: int) -> ProcState | None:
    """The declared process ``pid`` on ``pu``, or None (nothing is reported: see ``lookup``)."""
    unit = c.pus.get(pu)
    return unit.procs.get(pid) if unit is not None else None


def lookup(c: Checker, pu: str, pid: int, seq: int, t: int, what: str) -> ProcState | None:
    """The declared process ``pid`` on ``pu``; a ``pid-range`` violation if there is none."""
    unit = c.pus.get(pu)
    proc = unit.procs.get(pid) if unit is not None else None
    if proc is None:
        if pid == 0:
            why = f"{what} names pid 0 on {pu}, but pid 0 is RCS and appears only as a sender"
        else:
            why = f"{what} names pid {pid} on {pu}, which no proc event declared"
        c.fail(inv.PID_RANGE, seq, t, pu, pid, why)
    return proc


def acting(c: Checker, p: ProcState, seq: int, t: int, what: str) -> None:
    """Only the running process acts: "running: the cpu is executing this process"."""
    if p.state != RUNNING and p.left_running_t != c.now:
        # A process preempted at this same instant may still have its SVC recorded after
        # the preemption: the effect and the preemption are one instant.
        c.fail(
            inv.SINGLE_RUNNING,
            seq,
            t,
            p.pu,
            p.pid,
            f"{who(p)} {what} while it is {p.state or 'not booted'}, not running",
        )


def leave_processor(unit: PUState, p: ProcState) -> None:
    """``p`` stops running; a process dispatched before it and not taken off runs on."""
    if unit.running is p:
        others = unit.others
        unit.running = others.pop() if others else None
    elif unit.others and p in unit.others:
        unit.others.remove(p)


def on_proc(c: Checker, ev: Proc) -> None:
    """A process is declared."""
    unit = c.pus.get(ev.pu) or c.pu(ev.pu)
    pid = ev.pid
    if unit.booted:
        c.fail(
            inv.NO_DYNAMIC_PROCESSES,
            ev.seq,
            ev.t,
            ev.pu,
            pid,
            f"process {pid} ({ev.name}) is declared after {ev.pu} began running: "
            "processes are not dynamically generated",
        )
    if not 1 <= pid <= 255:
        c.fail(
            inv.PID_RANGE,
            ev.seq,
            ev.t,
            ev.pu,
            pid,
            f"process {ev.name} has pid {pid}, outside 1..255 (a pid is one byte; 0 is RCS)",
        )
    if pid in unit.procs:
        first = unit.procs[pid]
        c.fail(
            inv.PID_RANGE,
            ev.seq,
            ev.t,
            ev.pu,
            pid,
            f"pid {pid} is declared twice on {ev.pu} ({first.name} at seq {first.seq}, "
            f"then {ev.name})",
        )
        return
    children = [(a[0], a[1]) for a in ev.children]
    servers = [(a[0], a[1]) for a in ev.servers]
    unit.procs[pid] = ProcState(ev.pu, pid, ev.name, ev.priority, ev.seq, children, servers)


def on_state(c: Checker, ev: State) -> None:
    """A process changes state."""
    unit = c.pus.get(ev.pu) or c.pu(ev.pu)
    seq, t, cause = ev.seq, ev.t, ev.cause
    if cause == "boot":
        if unit.booted:
            c.fail(
                inv.NO_DYNAMIC_PROCESSES,
                seq,
                t,
                ev.pu,
                ev.pid,
                f"pid {ev.pid} boots after {ev.pu} began running: all processes go into "
                "the active state at power-on",
            )
    else:
        unit.booted = True
    p = unit.procs.get(ev.pid)
    if p is None:
        lookup(c, ev.pu, ev.pid, seq, t, "a state event")
        return
    if not unit.dirty:
        unit.dirty = True
        c.dirty.append(unit)
    unit.last_seq = seq
    tracked, frm, to = p.state, ev.from_, ev.to
    if frm == tracked and EDGES.get((frm, to)) == cause:
        pass  # an edge of Figure 4 with its cause (the common case, one test)
    elif tracked == FAULTED:
        c.fail(
            inv.LEGAL_TRANSITIONS,
            seq,
            t,
            ev.pu,
            p.pid,
            f"{who(p)} goes {frm} -> {to} after its fault: a faulted process never runs again",
        )
    elif frm != tracked:
        c.fail(
            inv.LEGAL_TRANSITIONS,
            seq,
            t,
            ev.pu,
            p.pid,
            f"{who(p)} goes {frm} -> {to}, but it was {tracked or 'not booted'}",
        )
    else:
        expected = EDGES.get((frm, to))
        if expected is None:
            c.fail(
                inv.LEGAL_TRANSITIONS,
                seq,
                t,
                ev.pu,
                p.pid,
                f"{who(p)} goes {frm} -> {to}, which is not a transition of Figure 4",
            )
        elif cause != expected:
            c.fail(
                inv.LEGAL_TRANSITIONS,
                seq,
                t,
                ev.pu,
                p.pid,
                f"{who(p)} goes {frm} -> {to} with cause {cause!r}; that edge is {expected!r}",
            )
    if ev.msg is not None and cause != "message":
        c.fail(
            inv.LEGAL_TRANSITIONS,
            seq,
            t,
            ev.pu,
            p.pid,
            f"{who(p)}'s {cause} transition names message {ev.msg}; only a wake-up does",
        )
    # Leave the tracked state.
    if tracked == RUNNING:
        if unit.running is p and not unit.others:  # (leave_processor, inlined: the hot path)
            unit.running = None
        else:
            leave_processor(unit, p)
        p.left_running_t = c.now
    elif tracked == ACTIVE:
        unit.active.pop(p.pid, None)
    # Enter the new one.
    if to == RUNNING:
        r = unit.running
        if r is not None and r is not p:
            c.fail(
                inv.SINGLE_RUNNING,
                seq,
                t,
                ev.pu,
                p.pid,
                f"{who(p)} starts running while {who(r)} is running on {ev.pu}",
            )
            unit.others.append(r)  # the log has not taken it off: it still runs
        unit.running = p
    elif to == ACTIVE:
        unit.active[p.pid] = p
        if cause == "message" and frm == WAIT:  # (a wake-up; any other edge is illegal)
            _check_wake(c, ev, p)
    elif to == WAIT:
        if p.wait_svc_t != c.now:
            c.fail(
                inv.WAIT_BY_SVC,
                seq,
                t,
                ev.pu,
                p.pid,
                f"{who(p)} enters wait without having just called the wait SVC",
            )
        if p.queued:
            c.fail(
                inv.WAIT_BY_SVC,
                seq,
                t,
                ev.pu,
                p.pid,
                f"{who(p)} enters wait with {p.queued} message(s) queued for it",
            )
    p.wait_svc_t = -1
    p.state = to


def _check_wake(c: Checker, ev: State, p: ProcState) -> None:
    """ "A process ... can't 'wake up' by itself from wait state.\""""
    msg = ev.msg
    if msg is None:
        c.fail(
            inv.NO_SELF_WAKE,
            ev.seq,
            ev.t,
            ev.pu,
            p.pid,
            f"{who(p)} is woken with no message",
        )
        return
    m = c.msgs.get(msg)
    if m is None or m.rcv_pu != p.pu or m.rcv_pid != p.pid or m.phase != QUEUED:
        c.fail(
            inv.NO_SELF_WAKE,
            ev.seq,
            ev.t,
            ev.pu,
            p.pid,
            f"{who(p)} is woken by message {msg}, which is not queued for it",
        )
    elif m.src_pu == p.pu and m.src_pid == p.pid:
        c.fail(
            inv.NO_SELF_WAKE,
            ev.seq,
            ev.t,
            ev.pu,
            p.pid,
            f"{who(p)} is woken by its own message {msg}",
        )


def on_svc(c: Checker, ev: Svc) -> None:
    """A supervisor call took effect."""
    unit = c.pus.get(ev.pu) or c.pu(ev.pu)
    unit.booted = True
    p = unit.procs.get(ev.pid)
    if p is None:
        lookup(c, ev.pu, ev.pid, ev.seq, ev.t, f"the {ev.svc} SVC")
        return
    if p.state != RUNNING:
        acting(c, p, ev.seq, ev.t, f"issues the {ev.svc} SVC")
    if ev.svc in WAIT_SVC_NAMES and ev.status == OK:
        p.wait_svc_t = c.now  # (the current instant, even if ev.t steps back)
        cur = p.current
        if cur is not None:  # "freed after the message is processed by the receiver"
            cur.phase = PROCESSED
            cur.t = ev.t
            p.current = None
    else:
        p.wait_svc_t = -1


def on_fault(c: Checker, ev: Fault) -> None:
    """A process fault: it leaves the state machine."""
    unit = c.pus.get(ev.pu) or c.pu(ev.pu)
    unit.booted = True
    p = unit.procs.get(ev.pid)
    if p is None:
        lookup(c, ev.pu, ev.pid, ev.seq, ev.t, "a fault event")
        return
    if p.state == FAULTED:
        c.fail(
            inv.LEGAL_TRANSITIONS,
            ev.seq,
            ev.t,
            ev.pu,
            p.pid,
            f"{who(p)} faults again: a faulted process never runs again",
        )
        return
    acting(c, p, ev.seq, ev.t, "faults")
    if p.state == RUNNING:
        leave_processor(unit, p)
        p.left_running_t = c.now
    elif p.state == ACTIVE:
        unit.active.pop(p.pid, None)
    p.state = FAULTED
    p.wait_svc_t = -1
    if not unit.dirty:
        unit.dirty = True
        c.dirty.append(unit)
    unit.last_seq = ev.seq


def check_dispatch(c: Checker, unit: PUState, t0: int) -> None:
    """After instant ``t0``: the highest-priority active process must be running."""
    top: ProcState | None = None
    for p in unit.active.values():
        if top is None or p.priority > top.priority:
            top = p
    if top is None:
        return
    run = unit.running
    if run is None:
        c.fail(
            inv.PRIORITY_DISPATCH,
            unit.last_seq,
            t0,
            unit.name,
            top.pid,
            f"{unit.name} stays idle after t={t0} us while {who(top)} is active",
        )
    elif top.priority > run.priority:
        c.fail(
            inv.PRIORITY_DISPATCH,
            unit.last_seq,
            t0,
            unit.name,
            top.pid,
            f"{who(top)}, priority {top.priority}, stays active after t={t0} us while "
            f"{who(run)}, priority {run.priority}, runs",
        )


def check_declarations(c: Checker) -> None:
    """Every declared child and server is a declared process."""
    for unit in c.pus.values():
        for p in unit.procs.values():
            for role, addresses in (("child", p.children), ("server", p.servers)):
                for pu, pid in addresses:
                    other = c.pus.get(pu)
                    if other is None or pid not in other.procs:
                        c.fail(
                            inv.PID_RANGE,
                            p.seq,
                            c.t_first or 0,
                            p.pu,
                            p.pid,
                            f"{who(p)} declares {role} {pu}/{pid}, which no proc event declared",
                        )
