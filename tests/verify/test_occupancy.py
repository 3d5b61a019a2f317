"""The busiest sliding window, computed in a stream, against brute force."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from yamabico.verify.occupancy import Occupancy


def brute_peak(periods: list[tuple[int, int]], t0: int, t_end: int, w: int) -> int:
    """Busy time of the busiest window [a, a + w) within the run, trying every a."""
    busy = [False] * (t_end - t0)
    for s, e in periods:
        for x in range(s, e):
            busy[x - t0] = True
    if t_end - t0 < w:
        return sum(busy)
    return max(sum(busy[a : a + w]) for a in range(t_end - t0 - w + 1))


@st.composite
def runs(draw: st.DrawFn) -> tuple[list[tuple[int, int]], int, int, int]:
    t0 = draw(st.integers(0, 20))
    w = draw(st.integers(1, 40))
    gaps = draw(st.lists(st.tuples(st.integers(1, 15), st.integers(1, 30)), max_size=12))
    periods = []
    t = t0 + draw(st.integers(0, 10))
    for gap, length in gaps:
        periods.append((t, t + length))
        t += length + gap
    t_end = t + draw(st.integers(0, 10))
    return periods, t0, t_end, w


@settings(max_examples=300, deadline=None)
@given(runs())
def test_the_streamed_peak_window_is_exact(
    run: tuple[list[tuple[int, int]], int, int, int],
) -> None:
    periods, t0, t_end, w = run
    occ = Occupancy(w, t0)
    for s, e in periods:
        occ.open(s)
        occ.close(e)
    info = occ.finish(t_end)
    assert info["peak_window"]["busy_us"] == brute_peak(periods, t0, t_end, w)
    assert info["busy_us"] == sum(e - s for s, e in periods)
    start, end = info["peak_window"]["start_us"], info["peak_window"]["end_us"]
    assert t0 <= start <= end <= max(t_end, t0 + w)


def test_an_open_period_is_closed_at_the_end() -> None:
    occ = Occupancy(10, 0)
    occ.open(5)
    info = occ.finish(30)
    assert info["busy_us"] == 25 and info["peak_window"]["fraction"] == 1.0


def test_memory_is_bounded_by_one_window() -> None:
    occ = Occupancy(100, 0)
    for i in range(50_000):
        occ.open(10 * i)
        occ.close(10 * i + 5)
    assert len(occ.starts) - occ.head <= 11
    assert len(occ.starts) <= 4096 + 12
    assert occ.finish(500_000)["peak_window"]["busy_us"] == 50


class _Reference(Occupancy):
    """A window's busy time as ``C(a + W) - C(a)`` through ``_before``, as defined."""

    __slots__ = ()

    def _candidate(self, a: int) -> None:
        busy = self._before(a + self.window) - self._before(a)
        if busy > self.peak_busy:
            self.peak_busy = busy
            self.peak_start = a


def _finish(cls: type[Occupancy], run: tuple[list[tuple[int, int]], int, int, int]) -> object:
    periods, t0, t_end, w = run
    occ = cls(w, t0)
    for s, e in periods:
        occ.open(s)
        occ.close(e)
    return occ.finish(t_end)


@settings(max_examples=300, deadline=None)
@given(runs())
def test_the_written_out_window_is_the_reference_one(
    run: tuple[list[tuple[int, int]], int, int, int],
) -> None:
    assert _finish(Occupancy, run) == _finish(_Reference, run)


def test_the_comparison_catches_a_window_one_microsecond_short() -> None:
    class Short(_Reference):
        __slots__ = ()

        def _candidate(self, a: int) -> None:  # a planted fault: [a, a + W - 1)
            busy = self._before(a + self.window - 1) - self._before(a)
            if busy > self.peak_busy:
                self.peak_busy = busy
                self.peak_start = a

    run = ([(0, 10), (12, 30)], 0, 40, 10)
    assert _finish(Short, run) != _finish(Occupancy, run)
    assert _finish(_Reference, run) == _finish(Occupancy, run)
