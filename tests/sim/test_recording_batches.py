"""The recorder's sinks take the kernel's batches and write what one event at a time wrote.

``record`` hands the kernel a ``CountingSink`` (in front of the Foxglove log and the
writer) that takes batches of records. The same recording through a sink that only
has ``emit`` (the kernel then builds each event and hands it over at the end of
each action) must give the same file, byte for byte, and the same counts.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from yamabico.sim import builtins, recording
from yamabico.sim.recording import CountingSink, record
from yamabico.trace.events import Event, MsgSend
from yamabico.trace.reader import open_log


class _OneByOne:
    """The recorder's sink behind ``emit`` only."""

    def __init__(self, inner: CountingSink) -> None:
        self.inner = inner

    @property
    def messages(self) -> int:
        return self.inner.messages

    def emit(self, event: Event) -> None:
        self.inner.emit(event)


@pytest.mark.parametrize("foxglove", [True, False])
@pytest.mark.parametrize("name", ["relay", "maze"])
def test_batches_write_the_bytes_of_one_event_at_a_time(
    name: str, foxglove: bool, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    scenario = builtins.load(name)
    batched = record(scenario, 0, tmp_path / "b.mcap", foxglove=foxglove, duration_us=3_000_000)
    real = recording.counting_sink
    monkeypatch.setattr(recording, "counting_sink", lambda *a, **k: _OneByOne(real(*a, **k)))
    one = record(scenario, 0, tmp_path / "a.mcap", foxglove=foxglove, duration_us=3_000_000)
    assert (tmp_path / "b.mcap").read_bytes() == (tmp_path / "a.mcap").read_bytes()
    assert (batched.events, batched.messages) == (one.events, one.messages)
    with open_log(tmp_path / "b.mcap") as log:
        sent = sum(type(e) is MsgSend for e in log.events())
    assert batched.messages == sent > 0
