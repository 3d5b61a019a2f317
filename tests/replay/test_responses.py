"""``/rcs/<pu>/<process>/response``: one row per job, its response time at its end."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.replay.helpers import kernel_events, read_rrd, replay_to
from yamabico.timing import Job, JobDeriver
from yamabico.trace.events import Proc


def test_each_job_is_a_row_of_its_process_response_track(tmp_path: Path) -> None:
    events = kernel_events()
    jobs: list[Job] = []
    JobDeriver(on_job=jobs.append).feed(events)
    names = {(e.pu, e.pid): e.name for e in events if isinstance(e, Proc)}
    rrd = tmp_path / "r.rrd"
    replay_to(rrd, events, timing=True)
    back = read_rrd(rrd)
    for (pu, pid), name in names.items():
        want = [(j.end_seq, j.response_us / 1000.0) for j in jobs if (j.pu, j.pid) == (pu, pid)]
        rows = back.entity(f"/rcs/{pu}/{name}/response")
        got = [(r["seq"], r["Scalars:scalars"][0]) for r in rows]
        assert [seq for seq, _ in got] == [seq for seq, _ in want], name
        assert [ms for _, ms in got] == pytest.approx([ms for _, ms in want]), name
        assert len(want) >= 2


def test_without_timing_there_is_no_response_track(tmp_path: Path) -> None:
    rrd = tmp_path / "r.rrd"
    replay_to(rrd, kernel_events())
    assert not [e for e in read_rrd(rrd).rows if e.endswith("/response")]
