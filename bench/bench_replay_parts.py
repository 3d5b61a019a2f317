"""Where a replay's processor time goes: each part of the work timed alone, in this process.

``bench_replay.py`` times whole commands; this script takes one log apart, to
show what a faster replay would have to make cheaper. Measured, best of
``--repeat``, with the garbage collector paused as the replay pauses it:

* reading: decoding every record of the log (``LogReader.records``);
* the rows: the replay's pass over records already decoded (written to an
  ``.rrd`` in a temporary folder), whole and with each group of tracks left
  out (its handlers made no-ops), so that each group's share is the difference;
* the audit: the verifier's checker over events already decoded, and the graph
  over the kinds of event it reads;
* for comparison, the columnar alternative to the state tracks' handlers: the
  state events' columns taken with comprehensions and split per process with
  numpy (what a pass over columns would still pay in Python, since msgspec
  decodes to objects: compare with the state and buffer tracks' share).

    python bench/bench_replay_parts.py --log PATH [--repeat 3]

Record a log first with ``bench_replay.py`` (it writes one when given no
``--log``) or ``yamabico record``.
"""

from __future__ import annotations

import argparse
import gc
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import networkx as nx
import numpy as np
import pyarrow as pa

from yamabico.replay import SaveTarget, audit, replay_events
from yamabico.replay.logtext import RcsLog
from yamabico.replay.rcs import RcsTracks
from yamabico.replay.world import TOPICS, WorldTracks
from yamabico.trace.events import State
from yamabico.trace.reader import open_log
from yamabico.verify import Checker, build_graph

#: The handlers of each group of tracks, by class.
GROUPS: dict[str, tuple[type, tuple[str, ...]]] = {
    "/rcs/log lines": (
        RcsLog,
        ("on_svc", "on_send", "on_deliver", "on_receive", "on_link_tx", "on_link_rx"),
    ),
    "state, buffer tracks": (RcsTracks, ("on_state", "on_buf_alloc", "on_buf_free")),
    "/world tracks": (WorldTracks, ("on_message",)),
}


def best(work: Callable[[], Any], repeat: int) -> float:
    """The best time [s] of ``repeat`` runs of ``work``, the collector paused."""
    times = []
    for _ in range(repeat):
        gc.collect()
        gc.disable()
        start = time.perf_counter()
        work()
        times.append(time.perf_counter() - start)
        gc.enable()
    return min(times)


def columnar_states(events: list[Any], batch: int = 1 << 16) -> None:
    """The state lanes' columns, per process, by comprehensions and numpy, batch by batch."""
    for i in range(0, len(events), batch):
        states = [e for e in events[i : i + batch] if type(e) is State]
        t = np.fromiter([e.t for e in states], np.int64, len(states))
        seq = np.fromiter([e.seq for e in states], np.int64, len(states))
        to = pa.array([e.to for e in states])
        codes: dict[tuple[str, int], int] = {}
        lane = np.fromiter(
            [codes.setdefault((e.pu, e.pid), len(codes)) for e in states], np.int64, len(states)
        )
        order = np.argsort(lane, kind="stable")
        for k in range(len(codes)):
            rows = order[lane[order] == k]
            _ = t[rows], seq[rows], to.take(pa.array(rows))


def main() -> None:
    """Time each part of a replay of ``--log``; print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--log", type=Path, required=True)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    log = open_log(args.log)
    t_read = best(lambda: sum(1 for _ in log.records(TOPICS)), args.repeat)
    records = list(log.records(TOPICS))
    events = [r for r in records if not isinstance(r, tuple)]
    with tempfile.TemporaryDirectory(prefix="bench-parts-") as tmp:
        target = SaveTarget(Path(tmp) / "out.rrd")

        def rows() -> None:
            replay_events(
                lambda: iter(()),
                (),
                target,
                check=False,
                graph_from=nx.MultiDiGraph,
                records=records,
            )

        t_rows = best(rows, args.repeat)
        without: dict[str, float] = {}
        for group, (cls, names) in GROUPS.items():
            saved = {name: getattr(cls, name) for name in names}
            for name in names:
                setattr(cls, name, lambda self, *a: None)
            try:
                without[group] = best(rows, args.repeat)
            finally:
                for name, handler in saved.items():
                    setattr(cls, name, handler)

    def check() -> None:
        checker = Checker()
        checker.feed(events)
        checker.report()

    t_check = best(check, args.repeat)
    kept = [e for e in events if type(e) in audit.GRAPH_KINDS]
    t_graph = best(lambda: build_graph(kept), args.repeat)
    t_columns = best(lambda: columnar_states(events), args.repeat)
    print(f"log: {len(events):,} events, {len(records) - len(events):,} /sim messages")
    print(f"reading (decode every record)       {t_read:6.2f} s")
    print(f"the rows (replay pass, decoded)     {t_rows:6.2f} s")
    for group, t in without.items():
        print(f"  of which {group:24s} {t_rows - t:6.2f} s")
    print(f"the checker (decoded events)        {t_check:6.2f} s")
    print(f"the graph (the kinds it reads)      {t_graph:6.2f} s")
    print(f"state lanes as columns (comparison) {t_columns:6.2f} s")


if __name__ == "__main__":
    main()
