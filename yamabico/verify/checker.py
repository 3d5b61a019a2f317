"""The streaming checker: one pass over the events, one handler per event kind.

Discussion: the loop does the work every event shares (seq and time order, the
end of an instant, events after ``run_end``) and then calls the handler of the
event's type from a table, as curio's kernel looks up its traps. Handlers live
with their concern: processes and the dispatcher (``procs``), messages and links
(``messages``), buffers (``buffers``). Rules about an *instant* (priority
dispatch, occupancy, a woken process left waiting) are checked when virtual time
advances past it: events with the same ``t`` are one instant, and what holds
between two instants is the state after the last event of the first.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any, Final

from yamabico.trace.events import (
    WAIT,
    BufAlloc,
    BufFree,
    Event,
    Fault,
    LinkRx,
    LinkTx,
    MsgDeliver,
    MsgReceive,
    MsgSend,
    Proc,
    RunEnd,
    State,
    Svc,
)
from yamabico.verify import buffers, copying, hierarchy, messages, procs, progress
from yamabico.verify import invariants as inv
from yamabico.verify.ids import UsedIds
from yamabico.verify.occupancy import Occupancy
from yamabico.verify.report import MAX_STORED, InvariantResult, Report, Violation
from yamabico.verify.state import BufState, MsgState, Pair, ProcState, PUState

_NEVER: Final = 2**63  # a time later than any event [us]
_BEFORE: Final = -(2**63)  # a time earlier than any event [us]

Handler = Callable[["Checker", Any], None]


def _kind(ev: Event) -> str:
    tag: str = type(ev).__struct_config__.tag  # type: ignore[assignment]
    return tag


class Checker:
    """Checks every invariant (``docs/invariants.md``) over a stream of events, in one pass."""

    def __init__(self, *, window_ms: int = 1000) -> None:
        if window_ms < 1:
            raise ValueError("window_ms must be >= 1")
        self.window_us = window_ms * 1000
        self.pus: dict[str, PUState] = {}
        self.msgs: dict[int, MsgState] = {}  # open messages: sent, not yet received
        self.bufs: dict[int, BufState] = {}  # held buffers
        self.msg_ids = UsedIds()  # every message id sent so far
        self.buf_ids = UsedIds()  # every buffer id allocated so far
        self.pairs: dict[tuple[str, int, str, int], Pair] = {}
        self.counts = [0] * len(inv.IDS)
        self.stored: list[list[Violation]] = [[] for _ in inv.IDS]
        self.now = _BEFORE  # the current instant [us]
        self.t_first: int | None = None
        self.next_seq = 0
        self.events = 0
        self.last: Event | None = None
        self.end: RunEnd | None = None  # the first run_end
        self.dirty: list[PUState] = []  # PUs whose dispatcher state changed this instant
        self.suspects: list[tuple[ProcState, int]] = []  # waiting processes given a message
        self.next_deadline = _NEVER  # when an open busy period may fill a window [us]
        self.finished = False
        self.table: dict[type, Handler] = {
            Proc: procs.on_proc,
            State: procs.on_state,
            Svc: procs.on_svc,
            Fault: procs.on_fault,
            BufAlloc: buffers.on_buf_alloc,
            BufFree: buffers.on_buf_free,
            MsgSend: messages.on_msg_send,
            MsgDeliver: messages.on_msg_deliver,
            MsgReceive: messages.on_msg_receive,
            LinkTx: messages.on_link_tx,
            LinkRx: messages.on_link_rx,
            RunEnd: _on_run_end,
        }
        self.progress = progress.Progress()
        progress.register(self)  # its handlers run after the ones above

    def copy(self) -> Checker:
        """An independent checker in this one's state: feeding either leaves the other as it was.

        What the explorer hands a child run at its branch point (``yamabico.verify.copying``:
        a deep copy written out, 17-42x faster than ``copy.deepcopy`` in docs/explore.md).
        """
        twin = Checker.__new__(Checker)
        copying.copy_checker(self, twin)
        return twin

    # -- recording -----------------------------------------------------------------

    def fail(self, which: int, seq: int, t: int, pu: str, pid: int | None, message: str) -> None:
        """Record a violation of invariant ``which`` (an index of ``invariants.IDS``)."""
        n = self.counts[which] + 1
        self.counts[which] = n
        if n <= MAX_STORED:
            self.stored[which].append(Violation(seq, t, pu, pid, message))

    def pu(self, name: str) -> PUState:
        """The record of PU ``name``, made on first sight."""
        unit = self.pus.get(name)
        if unit is None:
            t0 = self.t_first if self.t_first is not None else 0
            unit = self.pus[name] = PUState(name, Occupancy(self.window_us, t0))
        return unit

    # -- the pass ------------------------------------------------------------------

    def feed(self, events: Iterable[Event]) -> None:
        """Check ``events``, which continue whatever was fed before."""
        table = self.table
        expect = self.next_seq
        now = self.now
        n = self.events
        first = n + 1
        ended = self.end is not None
        ev: Event | None = self.last  # (the loop's variables outlive it: the count, the last)
        try:
            for n, ev in enumerate(events, first):
                seq = ev.seq
                if seq != expect:
                    self._seq_jump(ev, expect, first=n == 1)
                expect = seq + 1
                t = ev.t
                if t != now:
                    if t > now:
                        self.advance(t, seq)
                    else:
                        self.fail(
                            inv.SEQ_GAP_FREE,
                            seq,
                            t,
                            ev.pu,
                            None,
                            f"t goes back from {now} us to {t} us",
                        )
                    now = self.now
                if ended:
                    self._after_end(ev)
                kind = type(ev)
                table[kind](self, ev)
                if kind is RunEnd:  # (only its handler sets self.end)
                    ended = True
        finally:
            self.next_seq = expect
            self.events = n
            self.last = ev

    def _seq_jump(self, ev: Event, expect: int, *, first: bool) -> None:
        seq = ev.seq
        if first:
            what = f"the first event has seq {seq}, not 0"
        elif seq < expect:
            what = f"seq {seq} repeats or goes back (expected {expect})"
        else:
            what = f"seq jumps from {expect - 1} to {seq}: {seq - expect} event(s) missing"
        self.fail(inv.SEQ_GAP_FREE, seq, ev.t, ev.pu, None, what)

    def _after_end(self, ev: Event) -> None:
        end_seq = self.end.seq if self.end is not None else -1
        self.fail(
            inv.LOG_COMPLETE,
            ev.seq,
            ev.t,
            ev.pu,
            None,
            f"a {_kind(ev)} event follows run_end (seq {end_seq}): run_end must be the last event",
        )

    def advance(self, t: int, seq: int) -> None:
        """Virtual time moves on to ``t`` (at event ``seq``): close the current instant."""
        if self.t_first is None:
            self.t_first = t
            for unit in self.pus.values():
                unit.occupancy.t0 = t
        old = self.now
        dirty = self.dirty
        if dirty:
            for unit in dirty:
                self.close_instant(unit, old, check=True)
            dirty.clear()
        if self.progress.dirty:
            progress.close_instant(self, old)
        if self.suspects:
            for proc, at in self.suspects:
                if proc.state == WAIT and proc.queued > 0:
                    self.fail(
                        inv.WAIT_BY_SVC,
                        at,
                        old,
                        proc.pu,
                        proc.pid,
                        f"{procs.who(proc)} stayed in wait while {proc.queued} message(s) "
                        "were queued for it: a delivered message must wake its receiver",
                    )
            self.suspects.clear()
        self.now = t
        if t >= self.next_deadline:
            self._deadlines(t, seq)

    def close_instant(self, unit: PUState, t0: int, *, check: bool) -> None:
        """The state of ``unit`` after instant ``t0`` holds until the next one."""
        unit.dirty = False
        run = unit.running
        if check and unit.active:
            # priority-dispatch holds unless an active process outranks the running one
            # (or none runs): only then is the rule asked to say why
            if run is None:
                procs.check_dispatch(self, unit, t0)
            else:
                top = run.priority
                for p in unit.active.values():
                    if p.priority > top:
                        procs.check_dispatch(self, unit, t0)
                        break
        if run is not unit.boundary_proc:
            prev = unit.boundary_proc
            if prev is not None:
                prev.run_us += t0 - unit.boundary_since
            unit.boundary_proc = run
            unit.boundary_since = t0
            if run is None:
                unit.occupancy.close(t0)
            elif prev is None:
                unit.occupancy.open(t0)
                self.next_deadline = min(self.next_deadline, t0 + self.window_us)

    def _deadlines(self, t: int, seq: int) -> None:
        """Report every PU that has now been busy without a break for a whole window."""
        w = self.window_us
        nearest = _NEVER
        for unit in self.pus.values():
            occ = unit.occupancy
            since = occ.since
            if since is None or occ.reported:
                continue
            if t - since >= w:
                occ.reported = True
                run = unit.running
                self.fail(
                    inv.OCCUPANCY_UNDER_100,
                    seq,
                    t,
                    unit.name,
                    run.pid if run is not None else None,
                    f"PU {unit.name} has been busy without a break since t={since} us: "
                    f"100 % of a {w // 1000} ms window",
                )
            else:
                nearest = min(nearest, since + w)
        self.next_deadline = nearest

    # -- the end -------------------------------------------------------------------

    def finish(self, problem: str | None = None) -> list[InvariantResult]:
        """Run the end-of-log checks; the results of all invariants, in id order."""
        if self.finished:
            raise RuntimeError("this checker has finished: build a new one for another log")
        self.finished = True
        last, end = self.last, self.end
        if last is None:
            self.fail(inv.LOG_COMPLETE, 0, 0, "", None, problem or "the log holds no events")
        elif end is None:
            why = problem or "the run did not finish"
            self.fail(
                inv.LOG_COMPLETE,
                last.seq,
                last.t,
                last.pu,
                None,
                f"the log ends at seq {last.seq} ({_kind(last)}) without run_end: {why}",
            )
        elif problem is not None:
            self.fail(inv.LOG_COMPLETE, last.seq, last.t, last.pu, None, problem)
        complete = end is not None and problem is None
        occupancy: dict[str, Any] = {"window_us": self.window_us, "pus": []}
        if last is not None:
            t_end = self.now
            if end is not None and end.t_end > t_end:
                self.advance(end.t_end, end.seq)
                t_end = end.t_end
            for unit in self.dirty:
                self.close_instant(unit, t_end, check=False)
            self.dirty.clear()
            self._deadlines(t_end, last.seq)
            occupancy["pus"] = [
                self._occupancy_of(u, t_end, last, whole_run=complete) for u in self.pus.values()
            ]
            # "At the end" means after run_end; in a log cut short, only what settled
            # before its last recorded instant (the rest may go on in the next event).
            cutoff = _NEVER if complete else self.now
            messages.check_end(self, cutoff, last)
            buffers.check_end(self, cutoff, last)
            if complete or self.now > (self.t_first or 0):
                # A cut log that stops at power-on may not have declared every process yet.
                procs.check_declarations(self)
            hierarchy.check(self)
            if complete and end is not None:
                progress.check_end(self, idle=end.reason == "idle")
            else:
                progress.judge_suspects(self)  # a cut log: what its closed instants left
        results = []
        for i, name in enumerate(inv.IDS):
            r = InvariantResult(name, self.stored[i], self.counts[i])
            if i == inv.OCCUPANCY_UNDER_100:
                r.details = occupancy
            results.append(r)
        return results

    def _occupancy_of(
        self, unit: PUState, t_end: int, last: Event, *, whole_run: bool
    ) -> dict[str, Any]:
        occ = unit.occupancy
        if unit.boundary_proc is not None:
            unit.boundary_proc.run_us += t_end - unit.boundary_since
            unit.boundary_since = t_end
        info = occ.finish(t_end)
        duration = info["duration_us"]
        # The whole run is judged only when its end was recorded (a cut log's "run" is
        # whatever came before the cut); its windows are judged either way.
        if whole_run and duration > 0 and info["busy_us"] >= duration and not occ.reported:
            self.fail(
                inv.OCCUPANCY_UNDER_100,
                last.seq,
                last.t,
                unit.name,
                None,
                f"PU {unit.name} was busy for the whole run ({duration} us): 100 % occupancy",
            )
        info["pu"] = unit.name
        info["processes"] = [
            {
                "pid": p.pid,
                "name": p.name,
                "running_us": p.run_us,
                "share": p.run_us / duration if duration > 0 else 0.0,
            }
            for p in unit.procs.values()
        ]
        return info

    def report(self, *, problem: str | None = None, only: frozenset[str] | None = None) -> Report:
        """Finish and build the report, keeping the invariants in ``only`` (all if None)."""
        results = self.finish(problem)
        if only is not None:
            results = [r for r in results if r.id in only]
        complete = self.end is not None and problem is None
        return Report(results, self.events, complete, problem if problem else None)


def _on_run_end(c: Checker, ev: RunEnd) -> None:
    if c.end is None:
        c.end = ev
    if ev.t_end < ev.t:
        c.fail(
            inv.SEQ_GAP_FREE,
            ev.seq,
            ev.t,
            ev.pu,
            None,
            f"run_end says t_end={ev.t_end} us, before its own t={ev.t} us",
        )
