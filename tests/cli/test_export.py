"""``yamabico export LOG --perfetto OUT``: what it prints, what it refuses, what it leaves."""

from __future__ import annotations

import json
from pathlib import Path

import msgspec
import pytest
from perfetto.protos.perfetto.trace.perfetto_trace_pb2 import Trace, TrackEvent

from yamabico.cli import main
from yamabico.sim import builtins
from yamabico.sim.recording import record
from yamabico.trace.events import State
from yamabico.trace.reader import open_log
from yamabico.trace.writer import McapWriter


def run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    out, err = capsys.readouterr()
    code = exit_info.value.code
    return (code if isinstance(code, int) else 0), out, err


@pytest.fixture(scope="module")
def log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("export") / "corridor.mcap"
    record(builtins.load("corridor"), 0, path, duration_us=3_000_000)
    return path


def test_export_writes_the_trace_and_says_what_it_holds(
    log: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "c.pftrace"
    code, text, err = run(["export", str(log), "--perfetto", str(out)], capsys)
    assert code == 0, err
    assert text.startswith("exported ") and f"to {out}: 3 PU tracks, 6 process tracks" in text
    packets = Trace.FromString(out.read_bytes()).packet
    assert sum(p.HasField("track_descriptor") for p in packets) == 3 + 6 + 6
    assert list(tmp_path.iterdir()) == [out]  # no temporary file left beside it


def test_json_gives_the_counts(
    log: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "c.pftrace"
    code, text, err = run(["export", str(log), "--perfetto", str(out), "--json"], capsys)
    assert code == 0, err
    data = json.loads(text)
    with open_log(log) as reader:
        events = list(reader.events())
    assert data["events"] == len(events) and data["complete"] is True
    assert data["slices"] == sum(isinstance(e, State) and e.to == "running" for e in events)
    assert data["packets"] == len(Trace.FromString(out.read_bytes()).packet)


def test_an_existing_output_is_kept_without_force(
    log: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "c.pftrace"
    out.write_bytes(b"mine")
    code, _text, err = run(["export", str(log), "--perfetto", str(out)], capsys)
    assert code == 2 and err == f"error: --perfetto {out} exists; pass --force to replace it\n"
    assert out.read_bytes() == b"mine"
    code, _text, err = run(["export", str(log), "--perfetto", str(out), "--force"], capsys)
    assert code == 0, err
    assert out.read_bytes() != b"mine"


def test_the_input_is_never_the_output_even_with_force(
    log: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    copy = tmp_path / "copy.mcap"
    copy.write_bytes(log.read_bytes())
    code, _text, err = run(["export", str(copy), "--perfetto", str(copy), "--force"], capsys)
    assert code == 2 and "is the input" in err
    assert copy.read_bytes() == log.read_bytes()


def test_not_a_log_is_one_line_and_writes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "bad.mcap"
    bad.write_text("not mcap")
    out = tmp_path / "x.pftrace"
    code, _text, err = run(["export", str(bad), "--perfetto", str(out)], capsys)
    assert code == 2 and err.startswith("error: ") and err.count("\n") == 1
    assert not out.exists() and sorted(tmp_path.iterdir()) == [bad]


def test_a_missing_output_folder_is_one_line(
    log: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "no" / "x.pftrace"
    code, _text, err = run(["export", str(log), "--perfetto", str(out)], capsys)
    assert code == 2 and err.count("\n") == 1
    assert err.startswith(f"error: cannot write {out}: the folder {out.parent} does not exist")


def test_violations_become_instants_unless_no_verify(
    log: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    planted = tmp_path / "planted.mcap"
    with open_log(log) as reader:
        events = list(reader.events())
    i, ev = next((i, e) for i, e in enumerate(events) if isinstance(e, State) and e.cause == "wait")
    bad = msgspec.structs.replace(ev, to="active")  # running -> active "because of a wait"
    with McapWriter(planted, scenario_name="planted", seed=0) as writer:
        for e in [*events[:i], bad, *events[i + 1 :]]:
            writer.emit(e)
    names = {}
    for flag in ([], ["--no-verify"]):
        out = tmp_path / f"p{len(flag)}.pftrace"
        code, _text, err = run(["export", str(planted), "--perfetto", str(out), *flag], capsys)
        assert code == 0, err
        names[bool(flag)] = [
            p.track_event.name
            for p in Trace.FromString(out.read_bytes()).packet
            if p.track_event.type == TrackEvent.TYPE_INSTANT
            and not p.track_event.name.startswith(("send", "receive"))
        ]
    assert names[True] == []
    assert names[False] and all(n.startswith("[") for n in names[False])
