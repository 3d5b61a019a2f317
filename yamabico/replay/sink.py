"""Where a replay goes: an ``.rrd`` file, a spawned viewer, a running viewer, a local web viewer.

=================== =============================================================
no flag             spawn the native viewer (on 127.0.0.1:9876, or use the one
                    running there); with no display (Linux without
                    ``DISPLAY``/``WAYLAND_DISPLAY``) write ``LOG.rrd`` instead
``--save PATH``     write ``PATH`` (besides streaming, with ``--connect``/spawn)
``--connect URL``   stream to a running viewer (``rerun+http://host:port/proxy``)
``--serve``         write the recording, then host it with the web viewer bound to
                    127.0.0.1 only (Rerun's own default listens on every interface)
=================== =============================================================

The web viewer is the ``rerun`` command that ships with rerun-sdk
(``rerun --serve-web --bind 127.0.0.1``): the SDK's own ``serve_web_viewer``
binds every interface and cannot be told otherwise.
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
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, TYPE_CHECKING, Final, Protocol
from urllib.parse import quote, urlsplit

from yamabico.errors import YamabicoError
from yamabico.outputs import check_output, part_path

if TYPE_CHECKING:  # imported by the replay itself (yamabico.replay.core): not needed to plan
    import rerun as rr
    import rerun.blueprint as rrb

LOCALHOST: Final = "127.0.0.1"
#: The port of the native viewer (Rerun's default, so a running viewer is reused).
SPAWN_PORT: Final = 9876
#: How long to wait for the web viewer to accept connections [s].
SERVE_TIMEOUT_S: Final = 30.0
#: How long to wait for a viewer to take the whole recording [s].
FLUSH_TIMEOUT_S: Final = 600.0
#: How long to try to reach a viewer before replaying to it [s].
CONNECT_TIMEOUT_S: Final = 3.0


class ReplayTargetError(YamabicoError):
    """The viewer cannot be started or reached."""


class Target(Protocol):
    """An output of the recording, attached once the blueprint is known."""

    def attach(self, rec: rr.RecordingStream, blueprint: rrb.Blueprint) -> None:
        """Connect ``rec`` to this output."""

    def finish(self, rec: rr.RecordingStream) -> None:
        """Flush everything and release the output."""

    def describe(self) -> str:
        """Where the recording went, for the command's last line."""


@dataclass
class SaveTarget:
    """Write an ``.rrd`` file (beside it first, renamed into place when complete)."""

    path: Path
    _part: Path | None = field(default=None, repr=False)

    def attach(self, rec: rr.RecordingStream, blueprint: rrb.Blueprint) -> None:
        """Stream the recording into a temporary file beside ``path``."""
        _check_writable(self.path)
        self._part = _part_for(self.path)
        rec.save(self._part, default_blueprint=blueprint)

    def finish(self, rec: rr.RecordingStream) -> None:
        """Flush and close the file (writes its footer), then rename it onto ``path``."""
        rec.flush()
        rec.disconnect()
        _commit_part(self._part, self.path)

    def abort(self, rec: rr.RecordingStream) -> None:
        """Close and remove the unfinished file: no half recording under ``path``."""
        rec.disconnect()
        if self._part is not None:
            self._part.unlink(missing_ok=True)

    def describe(self) -> str:
        """Where the file is."""
        return f"wrote {self.path}"


@dataclass
class StreamTarget:
    """Stream to a viewer over gRPC (a spawned one when ``spawn``), and optionally a file."""

    url: str
    spawn: bool = False
    save: Path | None = None
    executable: str | None = field(default=None, repr=False)
    _part: Path | None = field(default=None, repr=False)

    def attach(self, rec: rr.RecordingStream, blueprint: rrb.Blueprint) -> None:
        """Start the viewer if asked, then connect."""
        import rerun as rr

        if self.spawn:
            start_viewer(SPAWN_PORT, executable=self.executable)
        else:
            _check_reachable(self.url)
        sinks: list[rr.GrpcSink | rr.FileSink] = [rr.GrpcSink(self.url)]
        if self.save is not None:
            _check_writable(self.save)
            self._part = _part_for(self.save)
            sinks.append(rr.FileSink(self._part))
        try:
            rec.set_sinks(*sinks, default_blueprint=blueprint)
        except ValueError as exc:
            raise ReplayTargetError(f"cannot stream to {self.url}: {exc}") from None

    def finish(self, rec: rr.RecordingStream) -> None:
        """Wait until the viewer has everything; rename the file into place, if any."""
        try:
            rec.flush(timeout_sec=FLUSH_TIMEOUT_S)
        except RuntimeError as exc:
            raise ReplayTargetError(
                f"lost the viewer at {self.url}: {exc}; use --save PATH.rrd instead"
            ) from None
        finally:
            rec.disconnect()
        if self.save is not None:
            _commit_part(self._part, self.save)

    def abort(self, rec: rr.RecordingStream) -> None:
        """Disconnect; remove the unfinished file, if any."""
        rec.disconnect()
        if self._part is not None:
            self._part.unlink(missing_ok=True)

    def describe(self) -> str:
        """Where the recording was streamed."""
        where = "the Rerun viewer" if self.spawn else self.url
        return f"streamed to {where}" + (f" and wrote {self.save}" if self.save else "")


def spawn_url() -> str:
    """The gRPC URL of the viewer :func:`start_viewer` starts."""
    return f"rerun+http://{LOCALHOST}:{SPAWN_PORT}/proxy"


def start_viewer(port: int, *, executable: str | None = None) -> None:
    """Start the native viewer listening on 127.0.0.1:``port``, unless one already does.

    Like ``rr.spawn``, but the viewer's gRPC server is bound to 127.0.0.1 (``rr.spawn``
    binds every interface) and a viewer that cannot open its window is reported
    at once, with its own reason, instead of after the connection times out.
    """
    if _accepts(port):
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
        while not _accepts(port):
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


def display_available() -> bool:
    """Whether a native viewer window can open here (Linux needs X11 or Wayland)."""
    if not sys.platform.startswith("linux"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def rrd_path_for(log_path: str | os.PathLike[str]) -> Path:
    """``logs/maze-s0.mcap`` -> ``logs/maze-s0.rrd``."""
    return Path(log_path).with_suffix(".rrd")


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
    elif _accepts(web_port):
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
    while not (_accepts(web_port) and _accepts(grpc_port)):
        if process.poll() is not None or time.monotonic() > deadline:
            viewer.stop()
            why = _last_error(errors) or "it did not start listening"
            errors.close()
            raise ReplayTargetError(f"the web viewer failed: {why}")
        time.sleep(0.05)
    errors.close()
    return viewer


def _accepts(port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.settimeout(0.2)
        return s.connect_ex((LOCALHOST, port)) == 0


def _check_reachable(url: str) -> None:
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


def _part_for(path: Path) -> Path:
    """The temporary file an ``.rrd`` is written to (``NAME.<random>.part``)."""
    try:
        return part_path(path)
    except OSError as exc:
        raise ReplayTargetError(f"cannot write {path}: {exc.strerror}") from None


def _commit_part(part: Path | None, path: Path) -> None:
    """Rename the finished recording onto ``path``."""
    if part is None:
        return
    try:
        os.replace(part, path)
    except OSError as exc:
        raise ReplayTargetError(
            f"cannot write {path}: {exc.strerror}; the recording is in {part}"
        ) from None


def _check_writable(path: Path) -> None:
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise ReplayTargetError(f"cannot write {path}: no directory {parent}")
    if path.is_dir():
        raise ReplayTargetError(f"cannot write {path}: it is a directory")


@dataclass
class Plan:
    """What ``yamabico replay`` does with a recording, from its flags."""

    target: Target
    notice: str | None = None  # one line for the user before the replay (no display)
    serve: Path | None = None  # host this file in the web viewer afterwards
    temporary: Path | None = None  # a directory to remove when done


def plan(
    log_path: str | os.PathLike[str],
    *,
    save: Path | None = None,
    serve: bool = False,
    connect: str | None = None,
    force: bool = False,
) -> Plan:
    """Choose the output from the command's flags (see the module's table).

    An ``.rrd`` the replay writes is never the log itself, and replaces an
    existing file only with ``force`` (:func:`yamabico.outputs.check_output`).
    """
    if serve and connect is not None:
        raise ReplayTargetError("use either --serve or --connect, not both")
    if save is not None:
        check_output(save, inputs=[log_path], suffixes=(".rrd",), force=force, what="--save")
    if serve:
        if save is not None:
            return Plan(SaveTarget(save), serve=save)
        tmp = Path(tempfile.mkdtemp(prefix="yamabico-replay-"))
        rrd = tmp / rrd_path_for(log_path).name
        return Plan(SaveTarget(rrd), serve=rrd, temporary=tmp)
    if connect is not None:
        return Plan(StreamTarget(connect_url(connect), save=save))
    if save is not None:
        return Plan(SaveTarget(save))
    if display_available():
        return Plan(StreamTarget(spawn_url(), spawn=True))
    rrd = rrd_path_for(log_path)
    check_output(rrd, inputs=[log_path], suffixes=(".rrd",), force=force, what="the recording")
    notice = (
        "no display available (DISPLAY and WAYLAND_DISPLAY are unset): "
        f"writing {rrd} instead; open it with: rerun {rrd}"
    )
    return Plan(SaveTarget(rrd), notice=notice)


def connect_url(text: str) -> str:
    """A viewer's URL; a bare port means the viewer on this machine."""
    if text.isdigit():
        return f"rerun+http://{LOCALHOST}:{int(text)}/proxy"
    if not text.startswith(("rerun://", "rerun+http://", "rerun+https://")):
        raise ReplayTargetError(
            f"--connect {text!r}: give a URL like rerun+http://127.0.0.1:9876/proxy or a port"
        )
    return text
