"""Recording speed: McapWriter against the raw mcap Writer, side by side in one run.

Both write N messages to /rcs/events with the same chunk size and zstd. The raw
Writer gets N payloads already encoded (the same bytes McapWriter will produce)
and their times; McapWriter gets the event objects and encodes them itself.
Goal: McapWriter at >= 0.7x the raw Writer's messages per second.

    python bench/bench_record.py [--events 200000] [--repeat 3]   (wall and CPU time)
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from collections.abc import Iterator

import msgspec
from mcap.writer import CompressionType, Writer

from yamabico.trace import events as ev
from yamabico.trace.events import Event
from yamabico.trace.writer import DEFAULT_CHUNK_SIZE, McapWriter


def synthetic_events(n: int) -> Iterator[Event]:
    """A realistic mix of ``n`` events: a parent on one PU pinging a child on another.

    Built by hand (no kernel): per round trip a send, its buffers, the link
    crossing, delivery, the child's wake-up, receive, compute and reply.
    """
    seq = t = msg = buf = 0
    a, b, link = "brain", "sonar", "brain-sonar"
    yield ev.Proc(
        seq=0, t=0, pu=a, pid=1, name="WALW", priority=10, program="walw", children=[(b, 2)]
    )
    yield ev.Proc(seq=1, t=0, pu=b, pid=2, name="SONAR", priority=20, program="sonar")
    seq = 2
    while seq < n - 1:
        batch: list[Event] = []
        for src, dst, spid, dpid, key in ((a, b, 1, 2, 0), (b, a, 2, 1, 1)):
            data = bytes([key, msg % 256, 7]).hex()
            batch += [
                ev.Svc(
                    seq=0,
                    t=t,
                    pu=src,
                    pid=spid,
                    svc="send",
                    args={"dst": [dst, dpid], "len": 3},
                    status="ok",
                ),
                ev.BufAlloc(seq=0, t=t, pu=src, buf=buf, size=3, msg=msg),
                ev.MsgSend(
                    seq=0,
                    t=t,
                    pu=src,
                    msg=msg,
                    src_pu=src,
                    src_pid=spid,
                    dst_pu=dst,
                    dst_pid=dpid,
                    len=3,
                    key=key,
                    data=data,
                    buf=buf,
                ),
                ev.LinkTx(seq=0, t=t, pu=src, msg=msg, link=link, to_pu=dst),
                ev.Svc(seq=0, t=t + 40, pu=src, pid=spid, svc="wait", args={}, status="ok"),
                ev.State(
                    seq=0, t=t + 40, pu=src, pid=spid, from_="running", to="wait", cause="wait"
                ),
                ev.LinkRx(seq=0, t=t + 400, pu=dst, msg=msg, link=link, from_pu=src),
                ev.BufFree(seq=0, t=t + 400, pu=src, buf=buf),
                ev.BufAlloc(seq=0, t=t + 400, pu=dst, buf=buf + 1, size=3, msg=msg),
                ev.MsgDeliver(seq=0, t=t + 400, pu=dst, msg=msg, pid=dpid, buf=buf + 1),
                ev.State(
                    seq=0,
                    t=t + 400,
                    pu=dst,
                    pid=dpid,
                    from_="wait",
                    to="active",
                    cause="message",
                    msg=msg,
                ),
                ev.State(
                    seq=0,
                    t=t + 400,
                    pu=dst,
                    pid=dpid,
                    from_="active",
                    to="running",
                    cause="dispatch",
                ),
                ev.MsgReceive(seq=0, t=t + 430, pu=dst, msg=msg, pid=dpid),
                ev.Svc(
                    seq=0, t=t + 460, pu=dst, pid=dpid, svc="compute", args={"us": 250}, status="ok"
                ),
                ev.BufFree(seq=0, t=t + 760, pu=dst, buf=buf + 1),
            ]
            t += 800
            msg += 1
            buf += 2
        for e in batch:
            if seq >= n - 1:
                break
            yield msgspec.structs.replace(e, seq=seq)
            seq += 1
    yield ev.RunEnd(seq=seq, t=t, pu=a, reason="duration", t_end=t)


def record_ours(path: str, events: list[Event]) -> tuple[float, float]:
    """Wall and CPU seconds for McapWriter to record ``events``."""
    start, cpu = time.perf_counter(), time.process_time()
    writer = McapWriter(path, scenario_name="bench", scenario_text="", seed=0)
    emit = writer.emit
    for event in events:
        emit(event)
    writer.close()
    return time.perf_counter() - start, time.process_time() - cpu


def record_raw(path: str, payloads: list[bytes], times_ns: list[int]) -> tuple[float, float]:
    """Wall and CPU seconds for the raw mcap Writer to write the same payloads."""
    start, cpu = time.perf_counter(), time.process_time()
    with open(path, "wb") as f:
        writer = Writer(f, chunk_size=DEFAULT_CHUNK_SIZE, compression=CompressionType.ZSTD)
        writer.start()
        schema = writer.register_schema("yamabico.trace.Event", "jsonschema", b"{}")
        channel = writer.register_channel("/rcs/events", "json", schema)
        add = writer.add_message
        for i, (data, t_ns) in enumerate(zip(payloads, times_ns, strict=True)):
            add(channel, t_ns, data, t_ns, i)
        writer.finish()  # type: ignore[no-untyped-call]
    return time.perf_counter() - start, time.process_time() - cpu


def main() -> None:
    """Run both writers alternately and print messages/s and the ratio."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--events", type=int, default=200_000)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    events = list(synthetic_events(args.events))
    payloads = [ev.encode(e) for e in events]
    times_ns = [e.t * 1000 for e in events]
    n = len(events)
    print(
        f"{n} events, mean payload {sum(map(len, payloads)) / n:.0f} bytes, "
        f"chunk {DEFAULT_CHUNK_SIZE // 1024} KiB zstd; best of {args.repeat}"
    )
    inf = float("inf")
    best_ours, best_raw = [inf, inf], [inf, inf]  # wall, cpu
    with tempfile.TemporaryDirectory() as tmp:
        ours, raw = os.path.join(tmp, "ours.mcap"), os.path.join(tmp, "raw.mcap")
        for _ in range(args.repeat):
            for best, took in (
                (best_raw, record_raw(raw, payloads, times_ns)),
                (best_ours, record_ours(ours, events)),
            ):
                best[0], best[1] = min(best[0], took[0]), min(best[1], took[1])
        sizes = os.path.getsize(ours), os.path.getsize(raw)
    print(f"{'':16s} {'wall msg/s':>12s} {'cpu msg/s':>12s}")
    for name, best, size in (
        ("raw mcap Writer", best_raw, sizes[1]),
        ("McapWriter", best_ours, sizes[0]),
    ):
        print(f"{name:16s} {n / best[0]:>12,.0f} {n / best[1]:>12,.0f}   ({size:,} bytes)")
    ratio_wall, ratio_cpu = best_raw[0] / best_ours[0], best_raw[1] / best_ours[1]
    print(f"ratio            {ratio_wall:11.2f}x {ratio_cpu:11.2f}x   (goal >= 0.70)")


if __name__ == "__main__":
    main()
