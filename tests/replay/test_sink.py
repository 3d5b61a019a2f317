"""Choosing the output from the flags; the web viewer listens on 127.0.0.1 only."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from yamabico.outputs import OutputError
from yamabico.replay import sink, viewer
from yamabico.replay.sink import SaveTarget, StreamTarget, display_available, plan, rrd_path_for
from yamabico.replay.viewer import ReplayTargetError, connect_url, serve_web


def test_no_flag_spawns_the_viewer_when_there_is_a_display(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setattr(sink, "display_available", lambda: True)
    chosen = plan("logs/maze-s0.mcap")
    assert isinstance(chosen.target, StreamTarget) and chosen.target.spawn
    assert chosen.target.url == "rerun+http://127.0.0.1:9876/proxy"
    assert chosen.notice is None


def test_no_flag_without_a_display_writes_the_log_with_suffix_rrd(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setattr(sink, "display_available", lambda: False)
    chosen = plan("logs/maze-s0.mcap")
    assert chosen.target == SaveTarget(Path("logs/maze-s0.rrd"))
    assert chosen.notice is not None and "\n" not in chosen.notice
    assert chosen.notice.startswith("no display available")
    assert chosen.notice.endswith("open it with: rerun logs/maze-s0.rrd")


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="X11/Wayland are Linux's")
def test_a_display_is_x11_or_wayland_on_linux(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert not display_available()
    monkeypatch.setenv("WAYLAND_DISPLAY", "wayland-0")
    assert display_available()
    monkeypatch.delenv("WAYLAND_DISPLAY")
    monkeypatch.setenv("DISPLAY", ":0")
    assert display_available()


def test_flags(tmp_path: Path) -> None:
    out = tmp_path / "x.rrd"
    assert plan("a.mcap", save=out).target == SaveTarget(out)
    connected = plan("a.mcap", connect="9877", save=out).target
    assert connected == StreamTarget("rerun+http://127.0.0.1:9877/proxy", save=out)
    served = plan("a.mcap", serve=True, save=out)
    assert served.target == SaveTarget(out) and served.serve == out and served.temporary is None
    temporary = plan("run/a.mcap", serve=True)
    assert temporary.temporary is not None and temporary.serve == temporary.temporary / "a.rrd"
    temporary.temporary.rmdir()


def test_bad_flags_are_user_errors(tmp_path: Path) -> None:
    with pytest.raises(ReplayTargetError, match="either --serve or --connect"):
        plan("a.mcap", serve=True, connect="9876")
    with pytest.raises(OutputError, match="does not exist"):
        plan("a.mcap", save=tmp_path / "missing" / "x.rrd")
    with pytest.raises(ReplayTargetError, match="give a URL"):
        connect_url("localhost:9876")
    assert connect_url("rerun+https://viewer.example/proxy") == "rerun+https://viewer.example/proxy"


def test_connecting_to_nobody_fails_early() -> None:
    target = StreamTarget(f"rerun+http://127.0.0.1:{viewer.free_port()}/proxy")
    with pytest.raises(ReplayTargetError, match="no viewer answers"):
        target.attach(None, None)  # type: ignore[arg-type]


def test_rrd_path_for() -> None:
    assert rrd_path_for("logs/maze-s0.mcap") == Path("logs/maze-s0.rrd")
    assert rrd_path_for("run") == Path("run.rrd")


def _listening(pid_ports: set[int]) -> list[tuple[str, int]]:
    """(address, port) of the IPv4/IPv6 sockets listening on those ports."""
    found = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            lines = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            local, state = line.split()[1], line.split()[3]
            address, port = local.rsplit(":", 1)
            if state == "0A" and int(port, 16) in pid_ports:  # 0A: LISTEN
                found.append((address, int(port, 16)))
    return found


@pytest.mark.skipif(not Path("/proc/net/tcp").exists(), reason="reads /proc/net/tcp")
def test_the_web_viewer_listens_on_localhost_only(tmp_path: Path) -> None:
    from tests.replay.helpers import kernel_events, replay_to

    rrd = tmp_path / "served.rrd"
    replay_to(rrd, kernel_events(until_us=5_000), check=False)
    viewer = serve_web(rrd)
    try:
        assert viewer.url.startswith(f"http://127.0.0.1:{viewer.web_port}/?url=rerun%2Bhttp")
        sockets = _listening({viewer.web_port, viewer.grpc_port})
        assert {port for _, port in sockets} == {viewer.web_port, viewer.grpc_port}
        assert {address for address, _ in sockets} == {"0100007F"}  # 127.0.0.1, nothing else
    finally:
        viewer.stop()
    assert viewer.process.poll() is not None


def test_the_native_viewer_is_started_on_localhost(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    started: list[list[str]] = []

    class Dead:
        """A viewer process that failed at once, saying why."""

        def __init__(self, argv: list[str], *, stderr: Any, **kw: Any) -> None:
            started.append(argv)
            stderr.write(b"INFO starting\nError: no X server\nINFO bye\n")

        def poll(self) -> int:
            return 1

    monkeypatch.setattr(subprocess, "Popen", Dead)
    port = viewer.free_port()
    with pytest.raises(ReplayTargetError, match="viewer failed: Error: no X server; use --save"):
        viewer.start_viewer(port, executable="rerun")
    assert started == [["rerun", "--bind", "127.0.0.1", "--port", str(port), "--expect-data-soon"]]
