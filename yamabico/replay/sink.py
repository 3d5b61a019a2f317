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

The viewers themselves, as processes, are :mod:`yamabico.replay.viewer`.
"""

from __future__ import annotations

import os
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Final, Protocol

from yamabico.outputs import check_output, part_path
from yamabico.replay.viewer import (
    SPAWN_PORT,
    ReplayTargetError,
    check_reachable,
    connect_url,
    spawn_url,
    start_viewer,
)

if TYPE_CHECKING:  # imported by the replay itself (yamabico.replay.core): not needed to plan
    import rerun as rr
    import rerun.blueprint as rrb

#: How long to wait for a viewer to take the whole recording [s].
FLUSH_TIMEOUT_S: Final = 600.0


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
            check_reachable(self.url)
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


def display_available() -> bool:
    """Whether a native viewer window can open here (Linux needs X11 or Wayland)."""
    if not sys.platform.startswith("linux"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def rrd_path_for(log_path: str | os.PathLike[str]) -> Path:
    """``logs/maze-s0.mcap`` -> ``logs/maze-s0.rrd``."""
    return Path(log_path).with_suffix(".rrd")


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
        return Plan(StreamTarget(spawn_url(SPAWN_PORT), spawn=True))
    rrd = rrd_path_for(log_path)
    check_output(rrd, inputs=[log_path], suffixes=(".rrd",), force=force, what="the recording")
    notice = (
        "no display available (DISPLAY and WAYLAND_DISPLAY are unset): "
        f"writing {rrd} instead; open it with: rerun {rrd}"
    )
    return Plan(SaveTarget(rrd), notice=notice)
