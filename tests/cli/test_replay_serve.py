"""``yamabico replay``: the progress bar, ``--serve --port``, and SIGTERM/SIGHUP clean-up."""

from __future__ import annotations

import io
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from rich.console import Console

from tests.replay.helpers import small_machine
from yamabico.cli import main
from yamabico.cli import replay as replay_cli
from yamabico.replay import SaveTarget, replay_log
from yamabico.replay.viewer import free_port
from yamabico.trace.writer import McapWriter

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture
def log(tmp_path: Path) -> Path:
    path = tmp_path / "small-s0.mcap"
    with McapWriter(path, scenario_name="small", seed=0) as writer:
        small_machine(writer).run(20_000)  # type: ignore[arg-type]
    return path


def test_replay_reports_its_progress_over_the_log(log: Path, tmp_path: Path) -> None:
    seen: list[int] = []
    result = replay_log(log, SaveTarget(tmp_path / "a.rrd"), on_progress=seen.append)
    assert seen and seen[-1] >= result.events  # the last report counts every record
    assert seen == sorted(seen)


def test_replay_shows_a_bar_on_a_terminal(
    log: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    screen = io.StringIO()
    monkeypatch.setattr(
        replay_cli, "err_console", lambda: Console(file=screen, force_terminal=True, width=120)
    )
    with pytest.raises(SystemExit):
        main(["replay", str(log), "--save", str(tmp_path / "a.rrd")])
    assert "replaying" in screen.getvalue() and "records" in screen.getvalue()
    screen.truncate(0)
    with pytest.raises(SystemExit):
        main(["replay", str(log), "--save", str(tmp_path / "b.rrd"), "-q"])
    assert screen.getvalue() == ""  # -q: no bar


def _children(pid: int) -> list[int]:
    """The processes whose parent is ``pid`` (from /proc)."""
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            found.append(int(stat.parent.name))
    return found


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads /proc (Linux)")
@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGHUP])
def test_a_stop_signal_stops_the_web_viewer_and_removes_its_folder(
    log: Path, tmp_path: Path, signum: int
) -> None:
    port = free_port()
    env = {**os.environ, "HOME": str(tmp_path)}  # Rerun's first-run files
    proc = subprocess.Popen(
        [sys.executable, "-m", "yamabico", "replay", str(log), "--serve", "--port", str(port)],
        cwd=ROOT,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert proc.stdout is not None
        summary = proc.stdout.readline()
        serving = proc.stdout.readline()
        assert serving.startswith(f"serving the web viewer at http://127.0.0.1:{port}/"), (
            summary,
            serving,
        )
        folder = Path(re.findall(r"wrote (\S+);", summary)[0]).parent
        assert folder.is_dir()
        children = _children(proc.pid)
        assert children  # the rerun web viewer
        proc.send_signal(signum)
        assert proc.wait(timeout=60) == 128 + signum
        deadline = time.monotonic() + 10
        while any(_alive(c) for c in children) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not any(_alive(c) for c in children)  # not left serving under PID 1
        assert not folder.exists()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def test_port_needs_serve(log: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main(["replay", str(log), "--port", "8080", "--save", "x.rrd"])
    assert exit_info.value.code == 2
    assert "--port needs --serve" in capsys.readouterr().err
