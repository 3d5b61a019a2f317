"""For all inputs: every command that reads a log exits 0, 1 or 2, in one line, in bounded memory.

A recorded run (with its scenario, so that ``reproduce`` re-runs it) is rewritten
with a random nesting depth in one SVC's arguments, a random time span (its
``run_end`` at any ``t`` up to 2**64 - 1) and a few random byte flips, then fed
to ``info``, ``verify``, ``graph``, ``reproduce``, ``export`` and ``timing`` in this
process
and to ``replay`` in a child whose peak memory is measured (``wait4``).
"""

from __future__ import annotations

import os
import resource
import sys
import tempfile
import threading
from functools import cache
from pathlib import Path

import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from mcap.writer import Writer

from yamabico.cli import main
from yamabico.trace import events as ev
from yamabico.trace.events import RunEnd, Svc
from yamabico.trace.reader import open_log
from yamabico.trace.writer import EVENTS_TOPIC, METADATA_NAME, SCENARIO_ATTACHMENT

#: Peak memory a command may reach on these small logs [MiB]: a replay takes ~200.
MAX_RSS_MIB = 1024

depths = st.integers(min_value=1, max_value=1200)
spans = st.one_of(st.integers(0, 10**8), st.integers(0, 2**64 - 1))
flips = st.lists(st.tuples(st.floats(0.0, 1.0, exclude_max=True), st.integers(1, 255)), max_size=3)


@cache
def _recorded() -> tuple[dict[str, str], str, list[bytes]]:
    """A short relay run: its metadata, its scenario and its events as JSON."""
    from yamabico.sim import builtins
    from yamabico.sim.recording import record

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "relay.mcap"
        record(builtins.load("relay"), 0, path, duration_us=300_000)
        with open_log(path) as log:
            assert log.scenario_text is not None
            return dict(log.metadata), log.scenario_text, [ev.encode(e) for e in log.events()]


def hostile_log(path: Path, depth: int, span: int, flipped: list[tuple[float, int]]) -> Path:
    """The recorded run with ``depth``-deep SVC arguments, ``run_end`` at ``span``, flips."""
    metadata, scenario, payloads = _recorded()
    payloads = list(payloads)
    i = next(j for j, p in enumerate(payloads) if b'"kind":"svc"' in p and b'"args":{}' in p)
    value = b'{"a":' * (depth - 1) + b"1" + b"}" * (depth - 1)
    payloads[i] = payloads[i].replace(b'"args":{}', b'"args":{"x":' + value + b"}")
    end = ev.decode(payloads[-1])
    assert isinstance(end, RunEnd)
    payloads[-1] = (
        payloads[-1]
        .replace(f'"t":{end.t},'.encode(), f'"t":{span},'.encode())
        .replace(f'"t_end":{end.t_end}'.encode(), f'"t_end":{span}'.encode())
    )
    with open(path, "wb") as f:
        writer = Writer(f, chunk_size=2048)
        writer.start()
        writer.add_metadata(METADATA_NAME, metadata)
        writer.add_attachment(0, 0, SCENARIO_ATTACHMENT, "application/toml", scenario.encode())
        schema = writer.register_schema("event", "jsonschema", b"{}")
        channel = writer.register_channel(EVENTS_TOPIC, "json", schema)
        for n, data in enumerate(payloads):
            writer.add_message(channel, n, data, n, n)
        writer.finish()  # type: ignore[no-untyped-call]
    flipped_bytes = bytearray(path.read_bytes())
    for where, mask in flipped:
        flipped_bytes[int(where * len(flipped_bytes))] ^= mask
    path.write_bytes(bytes(flipped_bytes))
    return path


def assert_well_behaved(code: int, err: str) -> None:
    assert code in (0, 1, 2), (code, err)
    assert "Traceback" not in err, err
    if code == 2:
        lines = err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("error: "), err


def run_main(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    with pytest.raises(SystemExit) as exit_info:
        main(args)
    _, err = capsys.readouterr()
    code = exit_info.value.code
    return (code if isinstance(code, int) else 0), err


def peak_rss_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # Linux: KiB


@settings(
    max_examples=25,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(depth=depths, span=spans, flipped=flips)
@example(depth=1, span=2**64 - 1, flipped=[])  # (each sample of its span would be a row)
def test_every_reading_command_exits_0_1_or_2_in_one_line(
    depth: int,
    span: int,
    flipped: list[tuple[float, int]],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    log = hostile_log(tmp_path / "hostile.mcap", depth, span, flipped)
    before = peak_rss_mib()
    for args in (
        ["info", str(log)],
        ["verify", str(log), "--quiet"],
        ["graph", str(log), "-o", str(tmp_path / "g.json")],
        ["reproduce", str(log)],
        ["export", str(log), "--perfetto", str(tmp_path / "o.pftrace"), "--no-verify"],
        ["timing", str(log)],
    ):
        code, err = run_main(args, capsys)
        assert_well_behaved(code, err)
    for out in ("g.json", "o.pftrace"):
        (tmp_path / out).unlink(missing_ok=True)  # (tmp_path is shared by the examples)
    assert peak_rss_mib() - before < MAX_RSS_MIB


def run_child(args: list[str], timeout_s: float) -> tuple[int, str, float]:
    """Run ``args``; its exit code, stderr and peak RSS [MiB] (killed after ``timeout_s``)."""
    with tempfile.TemporaryFile() as err:
        pid = os.posix_spawn(
            args[0],
            args,
            dict(os.environ),
            file_actions=[
                (os.POSIX_SPAWN_OPEN, 0, os.devnull, os.O_RDONLY, 0),
                (os.POSIX_SPAWN_OPEN, 1, os.devnull, os.O_WRONLY, 0),
                (os.POSIX_SPAWN_DUP2, err.fileno(), 2),
            ],
        )
        timer = threading.Timer(timeout_s, os.kill, (pid, 9))
        timer.start()
        try:
            _, status, usage = os.wait4(pid, 0)
        finally:
            timer.cancel()
        err.seek(0)
        return os.waitstatus_to_exitcode(status), err.read().decode(), usage.ru_maxrss / 1024


@settings(max_examples=3, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(depth=depths, span=spans, flipped=flips)
@example(depth=1, span=10**15, flipped=[])  # 30 years of virtual time: 10**10 samples before
def test_replay_exits_0_1_or_2_in_one_line_and_bounded_memory(
    depth: int, span: int, flipped: list[tuple[float, int]]
) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        log = hostile_log(Path(tmp) / "hostile.mcap", depth, span, flipped)
        args = [sys.executable, "-m", "yamabico", "replay", str(log), "--save", f"{tmp}/r.rrd"]
        code, err, rss = run_child(args, timeout_s=300)
    assert_well_behaved(code, err)
    assert rss < MAX_RSS_MIB, f"replay peaked at {rss:.0f} MiB"


def test_a_replay_of_a_span_of_2_to_the_64_is_refused_in_bounded_memory() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        log = hostile_log(Path(tmp) / "span.mcap", 1, 2**64 - 1, [])
        args = [sys.executable, "-m", "yamabico", "replay", str(log), "--save", f"{tmp}/r.rrd"]
        code, err, rss = run_child(args, timeout_s=300)
    assert_well_behaved(code, err)
    assert code == 2 and "beyond the replay's clock" in err
    assert rss < MAX_RSS_MIB


def test_the_hostile_log_is_valid_with_no_hostility(tmp_path: Path) -> None:
    # (the strategies start from a log every command accepts)
    log = hostile_log(tmp_path / "plain.mcap", 1, _span_of_the_run(), [])
    with open_log(log) as reader:
        events = list(reader.events())
        assert reader.complete
    assert any(isinstance(e, Svc) and e.args == {"x": 1} for e in events)


def _span_of_the_run() -> int:
    end = ev.decode(_recorded()[2][-1])
    assert isinstance(end, RunEnd)
    return end.t_end
