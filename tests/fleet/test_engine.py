"""The engines give every unit's result, in the units' order, whatever the workers."""

from __future__ import annotations

import time
from collections.abc import Iterator

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from yamabico.errors import YamabicoError
from yamabico.fleet import ProcessEngine, SerialEngine, default_workers, open_engine


def _square_slowly(n: int) -> int:
    # Early units sleep longer, so on processes they finish last: order must still hold.
    time.sleep(0.002 * (8 - n % 8))
    return n * n


def _fail_on_three(n: int) -> int:
    if n == 3:
        raise ValueError("unit 3 failed")
    return n


def test_the_serial_engine_maps_in_order() -> None:
    with SerialEngine() as engine:
        assert list(engine.map(_square_slowly, range(10))) == [n * n for n in range(10)]


def test_processes_give_results_in_the_units_order_though_they_finish_out_of_it() -> None:
    with ProcessEngine(2) as engine:
        assert list(engine.map(_square_slowly, range(40))) == [n * n for n in range(40)]


@settings(max_examples=10, deadline=None)
@given(st.lists(st.integers(-1000, 1000), max_size=30))
def test_process_and_serial_engines_agree(units: list[int]) -> None:
    with ProcessEngine(2) as engine:
        assert list(engine.map(abs, units)) == [abs(n) for n in units]


def test_a_units_exception_is_raised_at_its_place_in_the_order() -> None:
    with ProcessEngine(2) as engine:
        results = engine.map(_fail_on_three, range(10))
        assert [next(results) for _ in range(3)] == [0, 1, 2]
        with pytest.raises(ValueError, match="unit 3 failed"):
            next(results)


def test_only_a_few_units_per_worker_are_taken_from_a_stream_ahead_of_the_reader() -> None:
    taken: list[int] = []

    def stream() -> Iterator[int]:
        for n in range(1000):
            taken.append(n)
            yield n

    with ProcessEngine(2) as engine:
        results = engine.map(abs, stream())
        assert next(results) == 0
        assert len(taken) <= 2 * 4 + 1


def test_open_engine_picks_serial_for_one_worker_and_processes_for_more() -> None:
    assert isinstance(open_engine(1), SerialEngine)
    with open_engine(2) as engine:
        assert isinstance(engine, ProcessEngine)
        assert engine.workers == 2
    assert open_engine(None).workers == default_workers()


@pytest.mark.parametrize("workers", [0, -3])
def test_fewer_than_one_worker_is_a_usage_error(workers: int) -> None:
    with pytest.raises(YamabicoError, match="--workers must be at least 1"):
        open_engine(workers)
