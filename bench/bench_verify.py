"""Verifying a log against merely iterating its messages with the ``mcap`` reader.

A synthetic but valid trace of the kind the robot produces (a cycle of alarms,
local and inter-PU messages, preemptions, waits) is written once per size with
the trace writer. Then, side by side on the same file:

* ``mcap``: ``mcap.reader.make_reader(f).iter_messages()``, touching nothing;
* ``verify``: ``yamabico.verify.verify_log`` (our reader, then every invariant).

Printed: seconds and events per second of each, and the speed ratio
``mcap time / verify time`` (goal: >= 0.7). Peak RSS of a fresh subprocess that
verifies the file is printed for each size (goal: flat as the log grows).

    python bench/bench_verify.py [--sizes 1000000,5000000] [--repeat 3] [--dir DIR]
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

from mcap.reader import make_reader

from yamabico.trace.events import (
    BufAlloc,
    BufFree,
    Event,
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
from yamabico.trace.writer import McapWriter
from yamabico.verify import verify_log


def synthetic(n_events: int) -> Iterator[Event]:
    """About ``n_events`` valid events: WALW-like parent P, child C on brain, S on sonar.

    Each cycle: an alarm wakes P; P computes, sends C a message (C preempts P,
    answers, waits), sends S a message over the link and waits; S wakes on
    arrival, answers over the link, waits; P wakes on the answer, waits.
    """
    seq = 0
    t = 0

    def ev(cls: type, pu: str, **kw: object) -> Event:
        nonlocal seq
        e: Event = cls(seq=seq, t=t, pu=pu, **kw)
        seq += 1
        return e

    def state(pu: str, pid: int, frm: str | None, to: str, cause: str, msg: int | None = None
              ) -> Event:  # fmt: skip
        return ev(State, pu, pid=pid, from_=frm, to=to, cause=cause, msg=msg)

    def svc(pu: str, pid: int, name: str, **args: object) -> Event:
        return ev(Svc, pu, pid=pid, svc=name, args=args, status="ok")

    def send(pu: str, msg: int, buf: int, src: int, dst_pu: str, dst: int, data: bytes) -> Event:
        return ev(
            MsgSend, pu, msg=msg, src_pu=pu, src_pid=src, dst_pu=dst_pu, dst_pid=dst,
            len=len(data), key=data[0] if data else None, data=data.hex(), buf=buf,
        )  # fmt: skip

    yield ev(Proc, "brain", pid=1, name="P", priority=10, program="p",
             children=[("brain", 2), ("sonar", 1)])  # fmt: skip
    yield ev(Proc, "brain", pid=2, name="C", priority=20, program="c")
    yield ev(Proc, "sonar", pid=1, name="S", priority=5, program="s")
    for pu, pid in (("brain", 1), ("brain", 2), ("sonar", 1)):
        yield state(pu, pid, None, "active", "boot")
    yield state("brain", 2, "active", "running", "dispatch")
    yield state("sonar", 1, "active", "running", "dispatch")
    t = 60
    yield svc("brain", 2, "wait")
    yield state("brain", 2, "running", "wait", "wait")
    yield state("brain", 1, "active", "running", "dispatch")
    yield svc("sonar", 1, "wait")
    yield state("sonar", 1, "running", "wait", "wait")
    t = 120
    yield svc("brain", 1, "wait")
    yield state("brain", 1, "running", "wait", "wait")
    msg = buf = 0
    p_buf: int | None = None  # the buffer P is processing
    while seq < n_events - 60:
        t += 9_000
        msg += 1
        buf += 1
        alarm, alarm_buf = msg, buf
        yield ev(BufAlloc, "brain", buf=alarm_buf, size=1, msg=alarm)
        yield send("brain", alarm, alarm_buf, 0, "brain", 1, b"\x07")
        yield ev(MsgDeliver, "brain", msg=alarm, pid=1, buf=alarm_buf)
        yield state("brain", 1, "wait", "active", "message", alarm)
        yield state("brain", 1, "active", "running", "dispatch")
        yield ev(MsgReceive, "brain", msg=alarm, pid=1)
        p_buf = alarm_buf
        t += 50
        yield svc("brain", 1, "alarm", us=10_000, len=1)
        t += 400
        yield svc("brain", 1, "compute", us=380)
        t += 100
        msg += 1
        buf += 1
        local, local_buf = msg, buf
        yield svc("brain", 1, "send", dst=["brain", 2], len=3, key=0)
        yield ev(BufAlloc, "brain", buf=local_buf, size=3, msg=local)
        yield send("brain", local, local_buf, 1, "brain", 2, b"\x00\x10\x20")
        yield ev(MsgDeliver, "brain", msg=local, pid=2, buf=local_buf)
        yield state("brain", 2, "wait", "active", "message", local)
        yield state("brain", 1, "running", "active", "preempt")
        yield state("brain", 2, "active", "running", "dispatch")
        yield ev(MsgReceive, "brain", msg=local, pid=2)
        t += 200
        msg += 1
        buf += 1
        answer, answer_buf = msg, buf
        yield svc("brain", 2, "send", dst=["brain", 1], len=2, key=1)
        yield ev(BufAlloc, "brain", buf=answer_buf, size=2, msg=answer)
        yield send("brain", answer, answer_buf, 2, "brain", 1, b"\x01\x10")
        yield ev(MsgDeliver, "brain", msg=answer, pid=1, buf=answer_buf)
        t += 60
        yield svc("brain", 2, "wait")
        yield ev(BufFree, "brain", buf=local_buf)
        yield state("brain", 2, "running", "wait", "wait")
        yield state("brain", 1, "active", "running", "dispatch")
        t += 100
        msg += 1
        buf += 1
        remote, remote_buf = msg, buf
        yield svc("brain", 1, "send", dst=["sonar", 1], len=2, key=0)
        yield ev(BufAlloc, "brain", buf=remote_buf, size=2, msg=remote)
        yield send("brain", remote, remote_buf, 1, "sonar", 1, b"\x00\x05")
        yield ev(LinkTx, "brain", msg=remote, link="brain-sonar", to_pu="sonar")
        t += 60
        yield svc("brain", 1, "wait")
        yield ev(BufFree, "brain", buf=p_buf)
        yield ev(MsgReceive, "brain", msg=answer, pid=1)
        p_buf = answer_buf
        t += 60
        yield svc("brain", 1, "wait")
        yield ev(BufFree, "brain", buf=p_buf)
        yield state("brain", 1, "running", "wait", "wait")
        t += 700
        buf += 1
        s_buf = buf
        yield ev(BufAlloc, "sonar", buf=s_buf, size=2, msg=remote)
        yield ev(LinkRx, "sonar", msg=remote, link="brain-sonar", from_pu="brain")
        yield ev(BufFree, "brain", buf=remote_buf)
        yield ev(MsgDeliver, "sonar", msg=remote, pid=1, buf=s_buf)
        yield state("sonar", 1, "wait", "active", "message", remote)
        yield state("sonar", 1, "active", "running", "dispatch")
        yield ev(MsgReceive, "sonar", msg=remote, pid=1)
        t += 300
        msg += 1
        buf += 1
        reply, reply_buf = msg, buf
        yield svc("sonar", 1, "send", dst=["brain", 1], len=3, key=1)
        yield ev(BufAlloc, "sonar", buf=reply_buf, size=3, msg=reply)
        yield send("sonar", reply, reply_buf, 1, "brain", 1, b"\x01\x00\x2a")
        yield ev(LinkTx, "sonar", msg=reply, link="brain-sonar", to_pu="brain")
        t += 60
        yield svc("sonar", 1, "wait")
        yield ev(BufFree, "sonar", buf=s_buf)
        yield state("sonar", 1, "running", "wait", "wait")
        t += 700
        buf += 1
        b_buf = buf
        yield ev(BufAlloc, "brain", buf=b_buf, size=3, msg=reply)
        yield ev(LinkRx, "brain", msg=reply, link="brain-sonar", from_pu="sonar")
        yield ev(BufFree, "sonar", buf=reply_buf)
        yield ev(MsgDeliver, "brain", msg=reply, pid=1, buf=b_buf)
        yield state("brain", 1, "wait", "active", "message", reply)
        yield state("brain", 1, "active", "running", "dispatch")
        yield ev(MsgReceive, "brain", msg=reply, pid=1)
        t += 60
        yield svc("brain", 1, "wait")
        yield ev(BufFree, "brain", buf=b_buf)
        yield state("brain", 1, "running", "wait", "wait")
    t += 1000
    yield ev(RunEnd, "brain", reason="duration", t_end=t)


def write_log(path: Path, n_events: int) -> int:
    """Write the synthetic trace to ``path``; returns the number of events."""
    count = 0
    with McapWriter(path, scenario_name="bench-verify", seed=0) as writer:
        for e in synthetic(n_events):
            writer.emit(e)
            count += 1
        writer.close()
    return count


def time_mcap(path: Path) -> tuple[float, int]:
    """Seconds to iterate every message with the mcap reader, and how many there were."""
    t0 = time.perf_counter()
    n = 0
    with path.open("rb") as f:
        for _ in make_reader(f).iter_messages():
            n += 1
    return time.perf_counter() - t0, n


def time_verify(path: Path) -> tuple[float, int, bool]:
    """Seconds to verify the log, its event count and whether every invariant held."""
    t0 = time.perf_counter()
    report = verify_log(path)
    return time.perf_counter() - t0, report.events, report.ok


def peak_rss_mib(path: Path, what: str) -> float:
    """Peak RSS [MiB] of a fresh interpreter that runs ``what`` ('verify'/'mcap') on path."""
    out = subprocess.run(
        [sys.executable, __file__, "--child", what, str(path)],
        check=True,
        capture_output=True,
        text=True,
    )
    return float(out.stdout.strip().splitlines()[-1])


def child(what: str, path: Path) -> None:
    """In the subprocess: run one pass and print peak RSS in MiB."""
    if what == "verify":
        _, _, ok = time_verify(path)
        assert ok, "the synthetic trace must pass every invariant"
    else:
        time_mcap(path)
    print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)  # Linux: KiB


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="1000000,5000000", help="events per log, comma-sep")
    parser.add_argument("--repeat", type=int, default=3, help="best of R timings (first size)")
    parser.add_argument("--dir", type=Path, default=None, help="where to write the logs")
    parser.add_argument("--child", nargs=2, metavar=("WHAT", "PATH"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child(args.child[0], Path(args.child[1]))
        return
    sizes = [int(s) for s in args.sizes.split(",")]
    with tempfile.TemporaryDirectory(dir=args.dir) as tmp:
        for i, size in enumerate(sizes):
            path = Path(tmp) / f"bench-{size}.mcap"
            t0 = time.perf_counter()
            n = write_log(path, size)
            mib = path.stat().st_size / 2**20
            print(f"{n:,} events written in {time.perf_counter() - t0:.1f} s ({mib:.1f} MiB)")
            if i == 0:
                mcap_s = verify_s = float("inf")
                for _ in range(args.repeat):
                    t_m, n_m = time_mcap(path)
                    t_v, n_v, ok = time_verify(path)
                    mcap_s, verify_s = min(mcap_s, t_m), min(verify_s, t_v)
                assert n_m == n_v == n and ok, (n_m, n_v, n, ok)
                print(f"  mcap iter_messages: {mcap_s:6.2f} s  {n / mcap_s / 1e3:8.0f} k events/s")
                print(
                    f"  yamabico verify:    {verify_s:6.2f} s  {n / verify_s / 1e3:8.0f} k events/s"
                )
                print(
                    f"  ratio (mcap time / verify time): {mcap_s / verify_s:.2f}x  (goal >= 0.7x)"
                )
            rss_v = peak_rss_mib(path, "verify")
            rss_m = peak_rss_mib(path, "mcap")
            print(f"  peak RSS: verify {rss_v:.0f} MiB, mcap iteration {rss_m:.0f} MiB")
            os.unlink(path)


if __name__ == "__main__":
    main()
