"""Inputs that must not break the tools: every command exits 0, 1 or 2, at once, in one line.

Deep nesting, a FIFO, a malformed event, a corrupt summary section and a log cut
short, each fed to the commands that read logs.
"""

from __future__ import annotations

import os
import struct
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import msgspec
import pytest
from mcap.writer import Writer

from tests.verify.builder import baseline
from yamabico.cli import main
from yamabico.trace import events as ev
from yamabico.trace.events import MsgSend
from yamabico.trace.loghead import MAX_NESTING, nesting
from yamabico.trace.reader import MalformedEventError, open_log
from yamabico.trace.writer import McapWriter

RUN_META = {"format_version": "1", "scenario": "hostile", "seed": "0", "yamabico_version": "0"}
#: The first compute SVC of the baseline trace, and its arguments as written.
COMPUTE = 21
COMPUTE_ARGS = b'"args":{"us":200}'


def write_log(path: Path, payloads: list[bytes], **options: object) -> Path:
    """A log of ``payloads`` on /rcs/events, written by the plain mcap Writer."""
    with open(path, "wb") as f:
        writer = Writer(f, chunk_size=400, **options)  # type: ignore[arg-type]
        writer.start()
        writer.add_metadata("yamabico.run", RUN_META)
        schema = writer.register_schema("event", "jsonschema", b"{}")
        channel = writer.register_channel("/rcs/events", "json", schema)
        for i, data in enumerate(payloads):
            writer.add_message(channel, i * 1000, data, i * 1000, i)
        writer.finish()  # type: ignore[no-untyped-call]
    return path


def encoded() -> list[bytes]:
    """The baseline trace (valid, 83 events), one JSON message per event."""
    return [ev.encode(e) for e in baseline()]


def nested(depth: int) -> bytes:
    """The compute SVC's arguments nested ``depth`` levels deep (the args dict is 1)."""
    value = b'{"a":' * (depth - 1) + b"1" + b"}" * (depth - 1)
    return b'"args":{"us":' + value + b"}"


def with_event(i: int, raw: bytes) -> list[bytes]:
    out = encoded()
    out[i] = raw
    return out


def run_main(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as exit_info:
        main(args)
    out, err = capsys.readouterr()
    code = exit_info.value.code
    return (code if isinstance(code, int) else 0), out, err


def command(name: str, log: Path, tmp: Path) -> list[str]:
    """The command line of ``name`` reading ``log``, writing any output under ``tmp``."""
    extra = {
        "graph": ["-o", str(tmp / "g.json")],
        "replay": ["--save", str(tmp / "r.rrd"), "-q"],
        "export": ["--perfetto", str(tmp / "o.pftrace"), "--no-verify"],
    }
    return [name, str(log), *extra.get(name, [])]


READERS = ["info", "verify", "graph", "replay", "export"]


def assert_one_line_error(code: int, err: str, *needles: str) -> None:
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    assert "Traceback" not in err
    for needle in needles:
        assert needle in lines[0], lines[0]


# -- deep nesting ------------------------------------------------------------------------------


@pytest.mark.parametrize("name", READERS)
def test_an_event_nested_1000_deep_is_one_line_naming_it(
    name: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    raw = encoded()[COMPUTE].replace(COMPUTE_ARGS, nested(1000))
    log = write_log(tmp_path / "deep.mcap", with_event(COMPUTE, raw))
    code, _, err = run_main(command(name, log, tmp_path), capsys)
    assert_one_line_error(code, err, f"event #{COMPUTE} ", "nested more than")


def test_nesting_up_to_the_limit_is_read_and_one_more_level_is_not(tmp_path: Path) -> None:
    # The event is one level, its args dict a second: nested(d) makes the event d + 1 deep.
    ok = write_log(
        tmp_path / "ok.mcap",
        with_event(COMPUTE, encoded()[COMPUTE].replace(COMPUTE_ARGS, nested(MAX_NESTING - 1))),
    )
    with open_log(ok) as reader:
        svc = list(reader.events())[COMPUTE]
        assert isinstance(svc, ev.Svc) and 1 + nesting(svc.args) == MAX_NESTING
    over = write_log(
        tmp_path / "over.mcap",
        with_event(COMPUTE, encoded()[COMPUTE].replace(COMPUTE_ARGS, nested(MAX_NESTING))),
    )
    with open_log(over) as reader, pytest.raises(MalformedEventError, match="nested more"):
        list(reader.events())


def test_nesting_counts_lists_and_dicts_without_recursing() -> None:
    assert nesting(1) == 0
    assert nesting({"dst": ["A", 2], "len": 1}) == 2
    deep: object = 0
    for _ in range(100_000):
        deep = [deep]
    assert nesting(deep) == 100_000


# -- a FIFO or another file that is not a regular file ------------------------------------------


@pytest.mark.parametrize("name", [*READERS, "reproduce"])
def test_a_fifo_is_refused_at_once(name: str, tmp_path: Path) -> None:
    fifo = tmp_path / "pipe.mcap"
    os.mkfifo(fifo)
    args = [sys.executable, "-m", "yamabico", *command(name, fifo, tmp_path)]
    done = subprocess.run(args, capture_output=True, text=True, timeout=120, check=False)
    assert_one_line_error(done.returncode, done.stderr, "is a FIFO (named pipe)", "stream")


def test_a_character_device_is_refused(capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run_main(["info", os.devnull], capsys)
    assert_one_line_error(code, err, "is a character device")


# -- a malformed event: one rule for every command -------------------------------------------


@pytest.mark.parametrize("name", READERS)
def test_an_event_of_the_wrong_type_is_exit_2_in_every_command(
    name: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    raw = b'{"kind":"buf_free","seq":5,"t":"2","pu":"A","buf":1}'
    log = write_log(tmp_path / "bad.mcap", with_event(5, raw))
    code, _, err = run_main(command(name, log, tmp_path), capsys)
    assert_one_line_error(code, err, "event #5 ", "Expected `int`")


# -- a corrupt summary section -----------------------------------------------------------------


def corrupt_summary(src: Path, dst: Path) -> None:
    """Copy ``src`` with the length of its summary's first record made huge."""
    data = bytearray(src.read_bytes())
    footer = len(data) - 8 - 29
    assert data[footer] == 0x02
    summary_start = struct.unpack_from("<Q", data, footer + 9)[0]
    assert 0 < summary_start < footer
    struct.pack_into("<Q", data, summary_start + 1, 2**40)
    dst.write_bytes(bytes(data))


@pytest.mark.parametrize("name", READERS)
def test_a_corrupt_summary_falls_back_to_the_data_section_and_says_so(
    name: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    whole = write_log(tmp_path / "whole.mcap", encoded())
    log = tmp_path / "summary.mcap"
    corrupt_summary(whole, log)
    code, _, err = run_main(command(name, log, tmp_path), capsys)
    assert code == 0, err
    assert "note: " in err and "read linearly" in err and "summary" in err
    with open_log(log) as reader, open_log(whole) as intact:
        assert list(reader.events()) == list(intact.events())
        assert reader.complete
        assert reader.notes and not intact.notes


# -- reproduce of a log cut short --------------------------------------------------------------


def rewrite(src: Path, dst: Path, alter: Callable[[ev.Event], ev.Event] = lambda e: e) -> None:
    """Copy a log event by event through ``alter``, in small chunks (4 KiB)."""
    reserved = ("format_version", "scenario", "seed", "yamabico_version", "start_time_ns")
    with open_log(src) as log:
        meta = log.metadata
        with McapWriter(
            dst,
            scenario_name=meta["scenario"],
            scenario_text=log.scenario_text,
            seed=int(meta["seed"]),
            extra_metadata={k: v for k, v in meta.items() if k not in reserved},
            start_time_ns=int(meta["start_time_ns"]) if "start_time_ns" in meta else None,
            chunk_size=4096,
        ) as writer:
            for event in log.events():
                writer.emit(alter(event))


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from yamabico.sim import builtins
    from yamabico.sim.recording import record

    folder = tmp_path_factory.mktemp("cut")
    record(builtins.load("relay"), 0, folder / "one-chunk.mcap", duration_us=2_000_000)
    rewrite(folder / "one-chunk.mcap", folder / "relay.mcap")
    return folder / "relay.mcap"


def cut_short(src: Path, dst: Path) -> list[ev.Event]:
    """Copy ``src`` cut inside its events (in its second half); the events the copy holds."""
    data = src.read_bytes()
    with open_log(src) as log:
        total = sum(1 for _ in log.events())
    for eighths in (6, 5, 4):
        dst.write_bytes(data[: len(data) * eighths // 8])
        with open_log(dst) as log:
            events = list(log.events())
            assert not log.complete
        if 10 < len(events) < total:
            return events
    raise AssertionError("no cut inside the events")


def test_reproduce_of_a_cut_log_compares_what_it_holds(
    recorded: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cut = tmp_path / "cut.mcap"
    held = cut_short(recorded, cut)
    code, out, err = run_main(["reproduce", str(cut)], capsys)
    assert code == 0, out + err
    assert f"identical up to seq {held[-1].seq}, where the log ends (incomplete" in out


def test_reproduce_of_a_cut_log_finds_a_divergence_before_the_cut(
    recorded: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with open_log(recorded) as log:
        sends = [e.seq for e in log.events() if isinstance(e, MsgSend) and e.len > 0]
    target = sends[len(sends) // 8]  # early: before the cut

    def alter(e: ev.Event) -> ev.Event:
        if isinstance(e, MsgSend) and e.seq == target:
            return msgspec.structs.replace(e, data=bytes(e.len).hex())
        return e

    edited = tmp_path / "edited.mcap"
    rewrite(recorded, edited, alter)
    cut = tmp_path / "edited-cut.mcap"
    held = cut_short(edited, cut)
    assert held[-1].seq > target
    code, out, _ = run_main(["reproduce", str(cut)], capsys)
    assert code == 1, out
    assert f"diverged at seq {target} " in out


def test_reproduce_of_a_log_cut_in_its_scenario_says_it_is_cut(
    recorded: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    data = recorded.read_bytes()
    text = open_log(recorded).scenario_text
    assert text is not None
    inside = data.index(text.encode()[:40]) + 20  # within the scenario attachment
    cut = tmp_path / "head.mcap"
    cut.write_bytes(data[:inside])
    code, _, err = run_main(["reproduce", str(cut)], capsys)
    assert_one_line_error(code, err, "cut short before its first event")
    assert "not recorded by" not in err
