"""A batch appended as one run gives the bytes of the same events appended one by one.

``McapWriter.emit`` appends one message at a time (the rule of ``Writer.add_message``,
one chunk cut per message that takes the chunk over its size); ``emit_batch`` appends
a whole run at once and finds the cuts on the running sizes (numpy). Both must write the same file,
whatever the chunk size and wherever the batches and the other channels' messages fall.
"""

from __future__ import annotations

from collections.abc import Generator
from itertools import pairwise
from pathlib import Path
from typing import Any

from hypothesis import given, settings
from hypothesis import strategies as st

from yamabico.kernel import SVC, Compute, Context, Machine, Send, Wait
from yamabico.trace import ListSink
from yamabico.trace.records import WIDTH, events
from yamabico.trace.writer import McapWriter


def _ping(ctx: Context) -> Generator[SVC, Any, None]:
    yield Send(2, b"\x00abc")
    while True:
        msg = yield Wait()
        yield Compute(100)
        yield Send(msg.sender, msg.data)


def _pong(ctx: Context) -> Generator[SVC, Any, None]:
    while True:
        msg = yield Wait()
        yield Compute(7)
        yield Send(msg.sender, msg.data + b"!" if len(msg.data) < 40 else b"\x01")


def _records() -> list[Any]:
    """The flat records of a short kernel run (one batch)."""
    sink = ListSink()
    m = Machine(seed=0, sink=sink)
    m.add_pu("brain", pool_bytes=4096)
    m.add_process("brain", 1, "PING", _ping, priority=2)
    m.add_process("brain", 2, "PONG", _pong, priority=1)
    m.run(100_000)
    return [field for _, batch in sink.batches() for field in batch]


RECORDS = _records()
STARTS = []  # the index of each record's first field
_i = 0
while _i < len(RECORDS):
    STARTS.append(_i)
    _i += WIDTH[RECORDS[_i]]


def _write(
    path: Path,
    chunk_size: int,
    cuts: list[int],
    batched: bool,
    side: bool,
    first_seq: int = 0,
    start_time_ns: int | None = None,
) -> bytes:
    """Record RECORDS cut into batches at record ranks ``cuts``; the bytes of the file.

    ``first_seq`` is the first record's ``seq``; ``start_time_ns`` the writer's."""
    bounds = [0, *sorted(set(cuts)), len(STARTS)]
    with McapWriter(
        path,
        scenario_name="chunks",
        seed=0,
        chunk_size=chunk_size,
        start_time_ns=start_time_ns,
    ) as w:
        if side:
            w.add_channel("/side", {"title": "side", "type": "object"})
        for a, b in pairwise(bounds):
            if a == b:
                continue
            lo = STARTS[a]
            hi = STARTS[b] if b < len(STARTS) else len(RECORDS)
            batch = RECORDS[lo:hi]
            if batched:
                w.emit_batch(first_seq + a, batch)
            else:
                for event in events(first_seq + a, batch):
                    w.emit(event)
            if side:
                w.write_channel("/side", RECORDS[lo + 1], {"rank": a})
    return path.read_bytes()


@settings(max_examples=25, deadline=None)
@given(
    chunk_size=st.sampled_from([300, 1_000, 4_096, 128 * 1024]),
    cuts=st.lists(st.integers(0, 2_000), max_size=6),
    side=st.booleans(),
)
def test_a_batch_gives_the_bytes_of_its_events_one_by_one(
    tmp_path_factory: Any, chunk_size: int, cuts: list[int], side: bool
) -> None:
    tmp = tmp_path_factory.mktemp("chunks")
    cuts = [min(c, len(STARTS)) for c in cuts]
    one_by_one = _write(tmp / "a.mcap", chunk_size, cuts, batched=False, side=side)
    batched = _write(tmp / "b.mcap", chunk_size, cuts, batched=True, side=side)
    assert batched == one_by_one


def test_the_run_is_long_enough_to_cut_many_chunks() -> None:
    assert len(STARTS) > 2_000  # at chunk size 300 that is a thousand cuts


@settings(max_examples=10, deadline=None)
@given(
    cuts=st.lists(st.integers(0, 2_000), max_size=4),
    first_seq=st.integers(2**32 - 3_000, 2**32 + 10),
    start_time_ns=st.sampled_from([None, 2**63, 2**64 - 10**9]),
)
def test_sequences_past_u32_and_times_near_u64_are_written_alike(
    tmp_path_factory: Any, cuts: list[int], first_seq: int, start_time_ns: int | None
) -> None:
    """The MCAP sequence wraps at 2**32 and a log time saturates at 2**64 - 1 the same
    way in a run's heads (built at once) as in one message's."""
    tmp = tmp_path_factory.mktemp("wrap")
    cuts = [min(c, len(STARTS)) for c in cuts]
    args = (1_000, cuts)
    one = _write(tmp / "a.mcap", *args, False, False, first_seq, start_time_ns)
    run = _write(tmp / "b.mcap", *args, True, False, first_seq, start_time_ns)
    assert run == one
