"""McapWriter: the MCAP layout of docs/trace-format.md, checked with the plain ``mcap`` reader."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import msgspec
import pytest
from mcap.reader import make_reader
from mcap.records import Attachment, Chunk, Header, Metadata
from mcap.stream_reader import StreamReader

from tests.trace.strategies import ping_pong, write_log
from yamabico import __version__
from yamabico.errors import YamabicoError
from yamabico.trace import events as ev
from yamabico.trace.reader import open_log
from yamabico.trace.writer import McapWriter, interrupt_guard


class Pose(msgspec.Struct):
    x_m: float
    y_m: float


def mcap_messages(path: Path) -> list[tuple[str, int, int, int, bytes]]:
    """(topic, log_time, publish_time, sequence, data) of every message, by the mcap reader."""
    with open(path, "rb") as f:
        return [
            (c.topic, m.log_time, m.publish_time, m.sequence, m.data)
            for _, c, m in make_reader(f).iter_messages(log_time_order=False)
        ]


def test_one_message_per_event_with_times_and_sequence(tmp_path: Path) -> None:
    run = ping_pong(3)
    path = write_log(tmp_path / "run.mcap", run)
    assert mcap_messages(path) == [
        ("/rcs/events", e.t * 1000, e.t * 1000, e.seq, ev.encode(e)) for e in run
    ]


def test_events_channel_is_json_with_the_jsonschema_of_the_contract(tmp_path: Path) -> None:
    path = write_log(tmp_path / "run.mcap", ping_pong(1))
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    (channel,) = summary.channels.values()
    schema = summary.schemas[channel.schema_id]
    assert (channel.topic, channel.message_encoding) == ("/rcs/events", "json")
    assert schema.encoding == "jsonschema"
    assert json.loads(schema.data) == ev.json_schema()


def test_metadata_and_scenario_come_before_the_first_chunk(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    writer = McapWriter(
        path,
        scenario_name="pingpong",
        scenario_text='name = "pingpong"\n',
        seed=42,
        extra_metadata={"duration_s": "5", "author": "test"},
    )
    for event in ping_pong(1):
        writer.emit(event)
    writer.close()
    with open(path, "rb") as f:
        records = list(StreamReader(f, emit_chunks=True).records)
    kinds = [type(r) for r in records[:4]]
    assert kinds == [Header, Metadata, Attachment, Chunk]
    metadata, attachment = records[1], records[2]
    assert isinstance(metadata, Metadata) and isinstance(attachment, Attachment)
    assert metadata.name == "yamabico.run"
    assert metadata.metadata == {
        "format_version": "1",
        "scenario": "pingpong",
        "seed": "42",
        "yamabico_version": __version__,
        "author": "test",
        "duration_s": "5",
    }
    assert (attachment.name, attachment.media_type) == ("scenario.toml", "application/toml")
    assert (attachment.log_time, attachment.create_time) == (0, 0)
    assert attachment.data == b'name = "pingpong"\n'


def test_no_scenario_text_means_no_attachment(tmp_path: Path) -> None:
    path = write_log(tmp_path / "run.mcap", ping_pong(1), scenario_text=None)
    with open(path, "rb") as f:
        assert list(make_reader(f).iter_attachments()) == []


def test_extra_metadata_cannot_override_the_pinned_keys(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="seed"):
        McapWriter(tmp_path / "x.mcap", scenario_name="s", seed=0, extra_metadata={"seed": "1"})


def test_same_events_give_byte_identical_files(tmp_path: Path) -> None:
    run = ping_pong(200)
    first = write_log(tmp_path / "a.mcap", run, chunk_size=4096)
    second = write_log(tmp_path / "b.mcap", run, chunk_size=4096)
    assert first.read_bytes() == second.read_bytes()
    # The check can fail: another seed is another file.
    third = write_log(tmp_path / "c.mcap", run, chunk_size=4096, seed=1)
    assert third.read_bytes() != first.read_bytes()


def test_no_wall_clock_reaches_the_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    run = ping_pong(20)
    reference = write_log(tmp_path / "a.mcap", run).read_bytes()
    clock = iter(range(10**9, 10**10, 7919))
    monkeypatch.setattr(time, "time", lambda: float(next(clock)))
    monkeypatch.setattr(time, "time_ns", lambda: next(clock) * 10**9)
    assert write_log(tmp_path / "b.mcap", run).read_bytes() == reference


def test_chunks_stay_near_the_chunk_size(tmp_path: Path) -> None:
    path = write_log(tmp_path / "run.mcap", ping_pong(300), chunk_size=8192)
    with open(path, "rb") as f:
        chunks = [r for r in StreamReader(f, emit_chunks=True).records if isinstance(r, Chunk)]
    assert len(chunks) > 5
    assert all(c.compression == "zstd" for c in chunks)
    largest_event = 300  # bytes, far above any event of ping_pong
    assert all(c.uncompressed_size <= 8192 + largest_event + 2048 for c in chunks)


def test_each_complete_chunk_is_on_disk_before_close(tmp_path: Path) -> None:
    run = ping_pong(400, run_end=False)
    path = tmp_path / "open.mcap"
    writer = McapWriter(path, scenario_name="pingpong", seed=0, chunk_size=4096)
    for event in run:
        writer.emit(event)
    snapshot = tmp_path / "snapshot.mcap"
    assert not path.exists()  # written beside its name until it is finished
    snapshot.write_bytes(Path(writer.part_path).read_bytes())  # what a hard kill now would leave
    writer.close()
    assert path.exists() and not Path(writer.part_path).exists()
    with open_log(snapshot) as log:
        read = list(log.events())
        assert not log.complete
    assert 0 < len(read) < len(run)
    assert read == run[: len(read)]
    assert len(run) - len(read) < 200  # at most one chunk's worth is lost


def test_extra_json_channels(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    writer = McapWriter(path, scenario_name="maze", seed=0)
    writer.add_channel("/sim/pose", msgspec.json.schema(Pose))
    writer.add_channel("/sim/note", {"type": "object"})
    writer.write_channel("/sim/pose", 10, Pose(x_m=1.5, y_m=-2.0))
    writer.emit(ev.BufFree(seq=0, t=15, pu="a", buf=1))
    writer.write_channel("/sim/note", 20, {"text": "hi"})
    writer.write_channel("/sim/pose", 30, b'{"x_m":2.0,"y_m":0.0}')
    writer.close()
    assert [(t, lt, seq) for t, lt, _, seq, _ in mcap_messages(path)] == [
        ("/sim/pose", 10_000, 0),
        ("/rcs/events", 15_000, 0),
        ("/sim/note", 20_000, 0),
        ("/sim/pose", 30_000, 1),
    ]
    with open_log(path) as log:
        assert list(log.channel_messages(["/sim/pose"])) == [
            ("/sim/pose", 10, {"x_m": 1.5, "y_m": -2.0}),
            ("/sim/pose", 30, {"x_m": 2.0, "y_m": 0.0}),
        ]
        assert [m[0] for m in log.channel_messages()] == ["/sim/pose", "/sim/note", "/sim/pose"]


def test_channel_misuse_is_refused(tmp_path: Path) -> None:
    writer = McapWriter(tmp_path / "run.mcap", scenario_name="maze", seed=0)
    writer.add_channel("/sim/pose", {"type": "object"})
    with pytest.raises(ValueError, match="already registered"):
        writer.add_channel("/sim/pose", {"type": "object"})
    with pytest.raises(ValueError, match="already registered"):
        writer.add_channel("/rcs/events", {"type": "object"})
    with pytest.raises(ValueError, match="add_channel"):
        writer.write_channel("/sim/unknown", 0, b"{}")
    with pytest.raises(ValueError, match="add_channel"):
        writer.write_channel("/rcs/events", 0, b"{}")
    writer.close()


def test_out_of_range_time_is_clamped_in_mcap_but_kept_in_the_event(tmp_path: Path) -> None:
    bad = [ev.BufFree(seq=0, t=-5, pu="a", buf=1), ev.BufFree(seq=2**33, t=2**62, pu="a", buf=2)]
    path = write_log(tmp_path / "run.mcap", bad)
    assert [(lt, seq) for _, lt, _, seq, _ in mcap_messages(path)] == [(0, 0), (2**64 - 1, 0)]
    with open_log(path) as log:
        assert list(log.events()) == bad


@pytest.mark.parametrize("start_time_ns", [None, 2**63 + 7])
def test_out_of_range_times_are_clamped_alike_in_a_batch(
    tmp_path: Path, start_time_ns: int | None
) -> None:
    """A batch whose times leave int64 (or u64) takes the clamped path, to the same bytes."""
    bad: list[ev.Event] = [
        ev.BufFree(seq=0, t=-5, pu="a", buf=1),
        ev.BufFree(seq=1, t=3, pu="a", buf=2),
        ev.BufFree(seq=2, t=2**62, pu="a", buf=3),
    ]
    files = []
    for name, batched in (("one.mcap", False), ("run.mcap", True)):
        with McapWriter(
            tmp_path / name, scenario_name="s", seed=0, start_time_ns=start_time_ns
        ) as writer:
            if batched:
                writer.emit_events(bad)
            else:
                for event in bad:
                    writer.emit(event)
        files.append((tmp_path / name).read_bytes())
    assert files[0] == files[1]


def test_unwritable_path_is_a_user_error(tmp_path: Path) -> None:
    with pytest.raises(YamabicoError, match="cannot write"):
        McapWriter(tmp_path / "no" / "such" / "dir.mcap", scenario_name="s", seed=0)


def test_close_with_run_end_and_close_twice(tmp_path: Path) -> None:
    run = ping_pong(1)
    path = tmp_path / "run.mcap"
    writer = McapWriter(path, scenario_name="s", seed=0)
    for event in run[:-1]:
        writer.emit(event)
    last = run[-1]
    assert isinstance(last, ev.RunEnd)
    writer.close(last)
    writer.close()
    assert writer.closed
    with open_log(path) as log:
        assert list(log.events()) == run and log.complete


def test_finish_interrupted_appends_run_end(tmp_path: Path) -> None:
    run = ping_pong(2, run_end=False)
    path = tmp_path / "run.mcap"
    writer = McapWriter(path, scenario_name="s", seed=0)
    for event in run:
        writer.emit(event)
    writer.finish_interrupted(run[-1].t + 70)
    with open_log(path) as log:
        read = list(log.events())
        assert log.complete and log.problem is None
    end = ev.RunEnd(
        seq=len(run), t=run[-1].t + 70, pu=run[-1].pu, reason="interrupted", t_end=run[-1].t + 70
    )
    assert read == [*run, end]


def test_finish_interrupted_keeps_a_run_end_already_emitted(tmp_path: Path) -> None:
    run = ping_pong(1)
    path = tmp_path / "run.mcap"
    writer = McapWriter(path, scenario_name="s", seed=0)
    for event in run:
        writer.emit(event)
    writer.finish_interrupted(10**9)
    with open_log(path) as log:
        assert list(log.events()) == run


def test_keyboard_interrupt_in_the_with_block_finishes_the_log(tmp_path: Path) -> None:
    run = ping_pong(1, run_end=False)
    path = tmp_path / "run.mcap"
    with pytest.raises(KeyboardInterrupt), McapWriter(path, scenario_name="s", seed=0) as w:
        for event in run:
            w.emit(event)
        raise KeyboardInterrupt
    with open_log(path) as log:
        read = list(log.events())
        assert log.complete
    assert isinstance(read[-1], ev.RunEnd) and read[-1].reason == "interrupted"


def test_an_error_in_the_with_block_leaves_a_readable_incomplete_log_aside(
    tmp_path: Path,
) -> None:
    run = ping_pong(1, run_end=False)
    path = tmp_path / "run.mcap"
    path.write_bytes(b"the user's previous log")
    with pytest.raises(RuntimeError), McapWriter(path, scenario_name="s", seed=0) as w:
        for event in run:
            w.emit(event)
        raise RuntimeError("kernel bug")
    assert path.read_bytes() == b"the user's previous log"  # not replaced by half a run
    with open_log(w.part_path) as log:
        assert list(log.events()) == run
        assert not log.complete and "not run_end" in (log.problem or "")


def test_interrupt_guard_turns_the_first_signal_into_a_callback() -> None:
    calls: list[str] = []
    before = signal.getsignal(signal.SIGINT)
    with interrupt_guard(lambda: calls.append("stop")):
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(0.01)  # let the handler run
        assert calls == ["stop"]
        with pytest.raises(KeyboardInterrupt):
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.01)
    assert signal.getsignal(signal.SIGINT) is before


_RECORDER = """
import sys, time
from tests.trace.strategies import ping_pong
from yamabico.trace.writer import McapWriter
run = ping_pong(3000, run_end=False)
w = McapWriter(sys.argv[1], scenario_name="pingpong", scenario_text="x = 1\\n", seed=7,
               chunk_size=8192)
for i, event in enumerate(run):
    w.emit(event)
    if i == 5000:
        print("ready", flush=True)
    if i > 5000:
        time.sleep(0.0001)
"""


def test_a_hard_kill_leaves_every_complete_chunk_readable(tmp_path: Path) -> None:
    path = tmp_path / "killed.mcap"
    root = Path(__file__).resolve().parents[2]
    proc = subprocess.Popen(
        [sys.executable, "-c", _RECORDER, str(path)], cwd=root, stdout=subprocess.PIPE
    )
    assert proc.stdout is not None and proc.stdout.readline() == b"ready\n"
    proc.kill()
    proc.wait()
    assert not path.exists()  # no half log under the user's name
    (part,) = tmp_path.glob("killed.mcap.*.part")
    with open_log(part) as log:
        assert (log.metadata["seed"], log.scenario_text) == ("7", "x = 1\n")
        read = list(log.events())
        assert not log.complete
        assert "cut short" in (log.problem or "")
    assert len(read) > 4000
    assert read == ping_pong(3000, run_end=False)[: len(read)]


def test_a_writer_dropped_without_close_still_finishes_its_file(tmp_path: Path) -> None:
    import gc

    run = ping_pong(50)
    path = tmp_path / "forgot.mcap"
    writer = McapWriter(path, scenario_name="pingpong", seed=0)
    for event in run:
        writer.emit(event)
    with pytest.warns(RuntimeWarning, match="never closed"):
        del writer
        gc.collect()
    with open_log(path) as log:
        assert list(log.events()) == run
        assert log.complete


_FORGETFUL = """
import sys
from tests.trace.strategies import ping_pong
from yamabico.trace.writer import McapWriter
writer = McapWriter(sys.argv[1], scenario_name="pingpong", seed=0)
for event in ping_pong(200, run_end=False):
    writer.emit(event)
if sys.argv[2] == "interrupt":
    raise KeyboardInterrupt
"""


@pytest.mark.parametrize("how", ["exit", "interrupt"])
def test_a_script_that_forgets_close_leaves_a_finished_log(tmp_path: Path, how: str) -> None:
    path = tmp_path / "script.mcap"
    root = Path(__file__).resolve().parents[2]
    done = subprocess.run(
        [sys.executable, "-c", _FORGETFUL, str(path), how],
        cwd=root,
        capture_output=True,
        text=True,
    )
    assert "never closed" in done.stderr  # loudly
    with open_log(path) as log:
        read = list(log.events())
        assert log.complete  # summary and footer written
    assert read[:-1] == ping_pong(200, run_end=False)
    assert isinstance(read[-1], ev.RunEnd) and read[-1].reason == "interrupted"
