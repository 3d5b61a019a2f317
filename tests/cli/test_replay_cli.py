"""``yamabico replay``: outputs chosen by the flags, the no-display fallback, exit codes."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from tests.replay.helpers import read_rrd, rerun_cli, small_machine
from yamabico.cli import main
from yamabico.replay import sink
from yamabico.replay.viewer import WebViewer, free_port, rerun_executable
from yamabico.trace.writer import McapWriter


@pytest.fixture(autouse=True)
def _home(tmp_path_factory: pytest.TempPathFactory, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("HOME", str(tmp_path_factory.mktemp("home")))


@pytest.fixture
def log(tmp_path: Path) -> Path:
    path = tmp_path / "small-s0.mcap"
    with McapWriter(path, scenario_name="small", seed=0) as writer:
        small_machine(writer).run(20_000)  # type: ignore[arg-type]
    return path


@pytest.fixture
def viewer() -> Iterator[int]:
    """A running Rerun gRPC server on 127.0.0.1 (what a viewer listens with)."""
    port = free_port()
    argv = [rerun_executable(), "--serve-grpc", "--bind", "127.0.0.1", "--port", str(port)]
    process = subprocess.Popen(
        argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=dict(os.environ)
    )
    try:
        deadline = time.monotonic() + 30
        while not _accepts(port):
            assert process.poll() is None and time.monotonic() < deadline
            time.sleep(0.05)
        yield port
    finally:
        process.terminate()
        process.wait(timeout=10)


def _accepts(port: int) -> bool:
    with socket.socket() as s:
        return s.connect_ex(("127.0.0.1", port)) == 0


def run(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    """Run the command line; (exit code, stdout, stderr)."""
    with pytest.raises(SystemExit) as exit_info:
        main(args)
    out, err = capsys.readouterr()
    code = exit_info.value.code
    return (code if isinstance(code, int) else 0), out, err


def no_display(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(sys, "platform", "linux")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)


def test_save_writes_a_recording_rerun_accepts(
    log: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out.rrd"
    code, stdout, stderr = run(["replay", str(log), "--save", str(out)], capsys)
    assert (code, stderr) == (0, "")
    assert stdout.startswith("replayed ") and f"wrote {out}" in stdout
    assert "every invariant holds" in stdout
    assert rerun_cli("rrd", "verify", str(out)).returncode == 0
    assert read_rrd(out).entity("/rcs/log")


def test_without_a_display_it_says_so_in_one_line_and_writes_log_rrd(
    log: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    no_display(monkeypatch)
    code, stdout, stderr = run(["replay", str(log)], capsys)
    rrd = log.with_suffix(".rrd")
    assert code == 0 and rrd.is_file()
    assert stderr.count("\n") == 1
    assert stderr.startswith("warning: no display available")
    assert stderr.rstrip().endswith(f"open it with: rerun {rrd}")
    assert f"wrote {rrd}" in stdout


def test_quiet_prints_only_the_no_display_notice(
    log: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    no_display(monkeypatch)
    code, stdout, stderr = run(["replay", str(log), "--quiet"], capsys)
    assert (code, stdout) == (0, "")
    assert stderr.startswith("warning: no display available")


def test_no_verify_skips_the_audit(
    log: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out.rrd"
    code, stdout, _ = run(["replay", str(log), "--save", str(out), "--no-verify"], capsys)
    assert code == 0 and "invariant" not in stdout
    rrd = read_rrd(out)
    assert "/verify/summary" not in rrd.static and "/rcs/graph" in rrd.static


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["replay", "missing.mcap", "--save", "x.rrd"], "error: missing.mcap: no such file"),
        (["replay", "{log}", "--serve", "--connect", "9876"], "either --serve or --connect"),
        (["replay", "{log}", "--connect", "localhost:1"], "give a URL"),
        (["replay", "{log}", "--save", "/no/such/dir/x.rrd"], "does not exist"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(
    log: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    tmp_path: Path,
    args: list[str],
    message: str,
) -> None:
    monkeypatch.chdir(tmp_path)
    code, stdout, stderr = run([a.format(log=log) for a in args], capsys)
    assert code == 2 and stdout == ""
    assert stderr.startswith("error: ") and stderr.count("\n") == 1
    assert message in stderr


def test_a_file_that_is_not_a_log(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"not mcap at all")
    code, _, stderr = run(["replay", str(bad), "--save", str(tmp_path / "x.rrd")], capsys)
    assert code == 2 and "is not an MCAP file" in stderr


def test_connect_streams_to_a_running_viewer(
    log: Path, tmp_path: Path, viewer: int, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "also.rrd"
    code, stdout, stderr = run(
        ["replay", str(log), "--connect", str(viewer), "--save", str(out)], capsys
    )
    assert (code, stderr) == (0, "")
    assert f"streamed to rerun+http://127.0.0.1:{viewer}/proxy and wrote {out}" in stdout
    assert rerun_cli("rrd", "verify", str(out)).returncode == 0


def test_connect_to_nobody_fails_at_once(log: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, _, stderr = run(["replay", str(log), "--connect", str(free_port())], capsys)
    assert code == 2 and "no viewer answers" in stderr


def test_no_flag_with_a_display_uses_the_viewer_already_running(
    log: Path,
    viewer: int,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setenv("DISPLAY", ":99")
    monkeypatch.setattr(sink, "SPAWN_PORT", viewer)  # the fixture's server plays the viewer

    popen = subprocess.Popen

    def no_viewer(argv: list[str], **kw: Any) -> Any:
        assert "--expect-data-soon" not in argv, "a second viewer was started"
        return popen(argv, **kw)  # the audit's second process

    monkeypatch.setattr(subprocess, "Popen", no_viewer)
    code, stdout, stderr = run(["replay", str(log)], capsys)
    assert (code, stderr) == (0, "")
    assert "streamed to the Rerun viewer" in stdout
    assert not log.with_suffix(".rrd").exists()


@pytest.mark.skipif(
    bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")),
    reason="would open a real viewer window",
)
def test_a_viewer_that_cannot_open_its_window_is_one_line_error(
    log: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("DISPLAY", ":99")  # no X server answers there
    monkeypatch.setattr(sink, "SPAWN_PORT", free_port())
    code, _, stderr = run(["replay", str(log)], capsys)
    # The viewer dies either before it listens (its own error is shown) or just after
    # it accepted the stream (the stream is lost): a race of the viewer's start-up.
    # Either way the user gets one line, exit 2, and the way out.
    assert code == 2 and len(stderr.strip().splitlines()) == 1, stderr
    assert stderr.startswith(("error: the Rerun viewer failed: ", "error: lost the viewer at "))
    assert stderr.rstrip().endswith("use --save PATH.rrd instead")
    assert "Traceback" not in stderr


def test_serve_prints_the_local_url_and_cleans_up(
    log: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    served: list[WebViewer] = []

    def wait(self: WebViewer) -> int:  # instead of blocking until Ctrl-C
        served.append(self)
        self.stop()
        return 0

    monkeypatch.setattr(WebViewer, "wait", wait)
    code, stdout, _ = run(["replay", str(log), "--serve"], capsys)
    assert code == 0 and served
    url = served[0].url
    assert f"serving the web viewer at {url} " in stdout
    assert url.startswith("http://127.0.0.1:")
    rrd_dir = Path(stdout.split("wrote ", 1)[1].split(";", 1)[0]).parent
    assert not rrd_dir.exists()  # the temporary recording is removed


def test_replay_is_a_command(capsys: pytest.CaptureFixture[str]) -> None:
    code, stdout, _ = run(["--help"], capsys)
    assert code == 0 and "replay" in stdout
    code, stdout, _ = run(["replay", "--help"], capsys)
    for flag in ("--save", "--serve", "--connect", "--no-verify", "--quiet"):
        assert flag in stdout
