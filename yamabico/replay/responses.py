"""``/rcs/<pu>/<process>/response``: each job's response time, at the moment it ended.

A job (``yamabico.timing.jobs``) starts when a message is delivered to a waiting
process (or at boot) and ends at its next ``wait`` with an empty queue; the track
plots its response time [ms] at the job's end, on the same ``seq`` and
``sim_time`` clocks as the state tracks. It takes a second read of the events, so
``yamabico replay --timing`` asks for it rather than every replay paying for it.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Final

from yamabico.replay.columns import Recorder, Track, scalars
from yamabico.replay.names import ProcessTable
from yamabico.timing import Job, JobDeriver
from yamabico.trace.events import Event

FLUSH_EVERY: Final = 1 << 14  # rows between two sends: memory stays bounded


def log_responses(recorder: Recorder, procs: ProcessTable, events: Iterable[Event]) -> int:
    """Add every process's response-time track; returns the number of jobs."""
    tracks: dict[tuple[str, int], Track] = {}
    count = 0

    def on_job(job: Job) -> None:
        nonlocal count
        key = (job.pu, job.pid)
        track = tracks.get(key)
        if track is None:
            track = tracks[key] = Track(recorder, f"{procs.entity(*key)}/response", scalars, 3)
        track.flat.extend((job.end_t, job.end_seq, job.response_us / 1000.0))
        count += 1
        if not count % FLUSH_EVERY:
            recorder.flush_all()

    JobDeriver(on_job=on_job).feed(events)
    recorder.flush_all()
    return count
