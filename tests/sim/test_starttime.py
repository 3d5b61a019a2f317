"""``[run] start_time``: where t = 0 falls on the log's MCAP clock, checked like any key."""

from __future__ import annotations

import datetime as dt

import pytest
from hypothesis import given
from hypothesis import strategies as st

from yamabico.errors import ScenarioError
from yamabico.sim.scenario import load_text
from yamabico.sim.starttime import DEFAULT_START_TIME, DEFAULT_START_TIME_NS, to_ns

MINIMAL = """
name = "mini"
[run]
{line}
[world]
walls = [[0, 0, 10, 0]]
[robot]
start = [1.0, 1.0, 90]
"""


def _load(line: str) -> int:
    return load_text(MINIMAL.format(line=line), "mini.toml").start_time_ns


def test_the_default_is_the_first_day_of_1983() -> None:
    assert DEFAULT_START_TIME.isoformat() == "1983-01-01T00:00:00+00:00"
    assert _load("") == DEFAULT_START_TIME_NS == 410_227_200 * 10**9


@pytest.mark.parametrize(
    "line",
    [
        "start_time = 2001-02-03T04:05:06Z",
        "start_time = 2001-02-03T05:05:06+01:00",
        'start_time = "2001-02-03T04:05:06Z"',
        'start_time = "2001-02-03T04:05:06.000000+00:00"',
    ],
)
def test_a_date_time_with_an_offset_is_one_instant(line: str) -> None:
    assert _load(line) == 981_173_106 * 10**9


def test_fractions_of_a_second_are_kept_exactly() -> None:
    assert _load("start_time = 2001-02-03T04:05:06.123456Z") == 981_173_106_123_456_000


@pytest.mark.parametrize(
    ("line", "problem"),
    [
        ("start_time = 2001-02-03T04:05:06", "give its UTC offset"),
        ("start_time = 2001-02-03", "must be a date-time"),
        ("start_time = 5", "must be a date-time"),
        ('start_time = "yesterday"', "is not an ISO 8601 date-time"),
        ("start_time = 1969-12-31T23:59:59Z", "must be between 1970 and 2500"),
        ("start_time = 2500-01-01T00:00:00Z", "must be between 1970 and 2500"),
    ],
)
def test_a_bad_start_time_names_its_key_and_line(line: str, problem: str) -> None:
    with pytest.raises(ScenarioError) as err:
        _load(line)
    assert str(err.value).startswith("mini.toml:4: run.start_time: ")
    assert problem in str(err.value)


@given(st.datetimes(timezones=st.just(dt.UTC)))
def test_to_ns_counts_the_microseconds_since_the_epoch(when: dt.datetime) -> None:
    epoch = dt.datetime(1970, 1, 1, tzinfo=dt.UTC)
    assert to_ns(when) == (when - epoch) // dt.timedelta(microseconds=1) * 1000
