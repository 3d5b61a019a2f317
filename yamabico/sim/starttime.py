"""The run's start time on MCAP's clock: where virtual time 0 falls in a log.

A log's ``log_time`` is ``start_time_ns + t * 1000``, so a viewer with a wall-clock
timeline (Foxglove, Lichtblick) shows dates rather than 1970-01-01. It is a scenario
key (``[run] start_time``), never the wall clock: the same scenario and seed give the
same bytes. The trace's own ``t`` stays virtual microseconds from 0.
"""

from __future__ import annotations

import datetime as dt
from typing import Any, Final

from yamabico.sim.tomlcheck import Checker, Key, kind

#: The default: 1983-01-01T00:00:00Z, the year of the paper (docs/trace-format.md).
DEFAULT_START_TIME: Final = dt.datetime(1983, 1, 1, tzinfo=dt.UTC)
_EPOCH: Final = dt.datetime(1970, 1, 1, tzinfo=dt.UTC)
_LATEST: Final = dt.datetime(2500, 1, 1, tzinfo=dt.UTC)


def to_ns(when: dt.datetime) -> int:
    """Nanoseconds since the Unix epoch of an aware datetime (exact, no float)."""
    delta = when - _EPOCH
    return (delta.days * 86_400 + delta.seconds) * 1_000_000_000 + delta.microseconds * 1000


DEFAULT_START_TIME_NS: Final = to_ns(DEFAULT_START_TIME)


def start_time_ns(c: Checker, value: Any, key: Key) -> int:
    """``[run] start_time``: a TOML offset date-time (``1983-01-01T00:00:00Z``) or the same
    as an ISO 8601 string, with its UTC offset, between 1970 and 2500."""
    if isinstance(value, str):
        try:
            value = dt.datetime.fromisoformat(value)
        except ValueError:
            raise c.fail(key, f"{value!r} is not an ISO 8601 date-time") from None
    if not isinstance(value, dt.datetime):
        raise c.fail(key, f"must be a date-time such as 1983-01-01T00:00:00Z, not {kind(value)}")
    if value.tzinfo is None:
        raise c.fail(key, "give its UTC offset (e.g. 1983-01-01T00:00:00Z): one instant")
    if not _EPOCH <= value < _LATEST:
        raise c.fail(key, f"must be between 1970 and 2500, not {value.isoformat()}")
    return to_ns(value)
