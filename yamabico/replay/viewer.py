"""The Rerun viewer as a process: the native viewer, the web viewer, and reaching one.

Both are the ``rerun`` command that ships with rerun-sdk, bound to 127.0.0.1: the
SDK's own ``rr.spawn`` and ``serve_web_viewer`` bind every interface and cannot be
told otherwise.
"""

from __future__ import annotations

import importlib.util
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Final
from urllib.parse import quote, urlsplit

from yamabico.errors import YamabicoError

LOCALHOST: Final = "127.0.0.1"
#: The port of the native viewer (Rerun's default, so a running viewer is reused).
SPAWN_PORT: Final = 9876
#: How long to wait for the web viewer to accept connections [s].
SERVE_TIMEOUT_S: Final = 30.0
#: How long to try to reach a viewer before replaying to it [s].
CONNECT_TIMEOUT_S: Final = 3.0


class ReplayTargetError(YamabicoError):
    """The viewer cannot be started or reached."""


def spawn_url(port: int = SPAWN_PORT) -> str:
    """The gRPC URL of the viewer :func:`start_viewer` starts on ``port``."""
    return f"rerun+http://{LOCALHOST}:{port}/proxy"


def start_viewer(port: int, *, executable: str | None = None) -> None:
    """Start the native viewer listening on 127.0.0.1:``port``, unless one already does.

    Like ``rr.spawn``, but the viewer's gRPC server is bound to 127.0.0.1 (``rr.spawn``
    binds every interface) and a viewer that cannot open its window is reported
    at once, with its own reason, instead of after the connection times out.
    """
    if accepts(port):
        return  # a viewer is running already: reuse it, as rr.spawn does
    argv = [
        executable or rerun_executable(),
        "--bind",
        LOCALHOST,
        "--port",
        str(port),
        "--expect-data-soon",
    ]
    env = dict(os.environ, RERUN_APP_ONLY="true")  # what rr.spawn tells the viewer too
    errors = tempfile.TemporaryFile()  # noqa: SIM115 (read if the viewer dies)
    try:
        process = subprocess.Popen(
            argv,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=errors,
            env=env,
            start_new_session=True,  # the viewer outlives the replay
        )
    except OSError as exc:
        errors.close()
        raise ReplayTargetError(f"cannot start the Rerun viewer ({exc})") from None
    deadline = time.monotonic() + SERVE_TIMEOUT_S
    try:
        while not accepts(port):
            if process.poll() is not None or time.monotonic() > deadline:
                why = _last_error(errors) or "it did not start listening"
                raise ReplayTargetError(
                    f"the Rerun viewer failed: {why}; use --save PATH.rrd instead"
                )
            time.sleep(0.05)
    finally:
        errors.close()


def _last_error(errors: IO[bytes]) -> str | None:
    """The last line of a process's standard error that says what went wrong."""
    errors.seek(0)
    lines = errors.read().decode("utf-8", errors="replace").strip().splitlines()
    picked = [line for line in lines if "error" in line.lower()] or lines
    return picked[-1] if picked else None


def rerun_executable() -> str:
    """The ``rerun`` command that ships with rerun-sdk (the viewer and its CLI)."""
    candidates: list[Path] = []
    spec = importlib.util.find_spec("rerun_cli")  # the wheel's own binary, whatever PATH says
    if spec is not None and spec.origin is not None:
        candidates.append(Path(spec.origin).parent / "rerun")
    candidates.append(Path(sys.executable).parent / "rerun")
    for path in candidates:
        for exe in (path, path.with_suffix(".exe")):
            if exe.is_file() and os.access(exe, os.X_OK):
                return str(exe)
    found = shutil.which("rerun")
    if found is None:
        raise ReplayTargetError("cannot find the 'rerun' command; reinstall rerun-sdk")
    return found


def free_port() -> int:
    """A TCP port free on 127.0.0.1 right now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((LOCALHOST, 0))
        port: int = s.getsockname()[1]
        return port


@dataclass
class WebViewer:
    """A running ``rerun --serve-web`` process hosting one recording on 127.0.0.1."""

    process: subprocess.Popen[bytes]
    url: str
    web_port: int
    grpc_port: int

    def wait(self) -> int:
        """Block until the server exits (Ctrl-C stops it)."""
        try:
            return self.process.wait()
        except KeyboardInterrupt:
            self.stop()
            return 0

    def stop(self) -> None:
        """Stop the server."""
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()


def serve_web(
    rrd: Path, *, executable: str | None = None, web_port: int | None = None
) -> WebViewer:
    """Host ``rrd`` in the web viewer, listening on 127.0.0.1 only; return once it answers.

    ``web_port`` is the web viewer's port (default: a free one); it must be free.
    """
    if web_port is None:
        web_port = free_port()
    elif accepts(web_port):
        raise ReplayTargetError(f"--port {web_port}: something listens there already")
    grpc_port = free_port()
    while grpc_port == web_port:
        grpc_port = free_port()
    argv = [
        executable or rerun_executable(),
        "--serve-web",
        "--bind",
        LOCALHOST,
        "--web-viewer-port",
        str(web_port),
        "--port",
        str(grpc_port),
        str(rrd),
    ]
    env = dict(os.environ, RERUN_APP_ONLY="true")
    errors = tempfile.TemporaryFile()  # noqa: SIM115 (read if the server dies)
    try:
        process = subprocess.Popen(
            argv, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=errors, env=env
        )
    except OSError as exc:
        errors.close()
        raise ReplayTargetError(f"cannot start the web viewer ({exc})") from None
    grpc_url = f"rerun+http://{LOCALHOST}:{grpc_port}/proxy"
    url = f"http://{LOCALHOST}:{web_port}/?url={quote(grpc_url, safe='')}"
    viewer = WebViewer(process, url, web_port, grpc_port)
    deadline = time.monotonic() + SERVE_TIMEOUT_S
    while not (accepts(web_port) and accepts(grpc_port)):
        if process.poll() is not None or time.monotonic() > deadline:
            viewer.stop()
            why = _last_error(errors) or "it did not start listening"
            errors.close()
            raise ReplayTargetError(f"the web viewer failed: {why}")
        time.sleep(0.05)
    errors.close()
    return viewer


def accepts(port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.settimeout(0.2)
        return s.connect_ex((LOCALHOST, port)) == 0


def check_reachable(url: str) -> None:
    """Fail early, with a hint, when no viewer listens at ``url``."""
    parts = urlsplit(url.replace("rerun+", "", 1).replace("rerun://", "https://", 1))
    default = 443 if parts.scheme == "https" else SPAWN_PORT
    try:
        host, port = parts.hostname or LOCALHOST, parts.port or default
    except ValueError:
        raise ReplayTargetError(f"--connect {url!r}: the port is not a number") from None
    try:
        with socket.create_connection((host, port), timeout=CONNECT_TIMEOUT_S):
            pass
    except OSError as exc:
        raise ReplayTargetError(
            f"no viewer answers at {url} ({exc.strerror or exc}); start one with 'rerun'"
        ) from None


def connect_url(text: str) -> str:
    """A viewer's URL; a bare port means the viewer on this machine."""
    if text.isdigit():
        return f"rerun+http://{LOCALHOST}:{int(text)}/proxy"
    if not text.startswith(("rerun://", "rerun+http://", "rerun+https://")):
        raise ReplayTargetError(
            f"--connect {text!r}: give a URL like rerun+http://127.0.0.1:9876/proxy or a port"
        )
    return text
