"""The streaming statistics against their definitions, for all inputs."""

from __future__ import annotations

import itertools
import math

from hypothesis import given, settings
from hypothesis import strategies as st

from yamabico.timing.stats import Dmin, Top


def nearest_rank(values: list[int], q: float) -> int:
    ordered = sorted(values)
    return ordered[max(1, math.ceil(q * len(ordered))) - 1]


@settings(max_examples=60, deadline=None)
@given(st.lists(st.integers(0, 10_000), min_size=1, max_size=700))
def test_top_gives_the_exact_p99(values: list[int]) -> None:
    top = Top()
    for v in values:
        top.add(v)
    assert top.quantile() == nearest_rank(values, 0.99)
    assert top.quantile(1.0) == max(values)
    assert len(top.heap) == len(values) // 100 + 1  # one value kept per hundred


def test_top_is_empty_before_any_sample() -> None:
    assert Top().quantile() is None


@settings(max_examples=60, deadline=None)
@given(st.lists(st.integers(0, 5000), min_size=1, max_size=60), st.integers(1, 6))
def test_dmin_is_the_least_window_of_k_releases(gaps: list[int], depth: int) -> None:
    times = [sum(gaps[:i]) for i in range(len(gaps) + 1)]
    d = Dmin(depth)
    for t in times:
        d.add(t)
    expected = [
        min(times[i + k + 1] - times[i] for i in range(len(times) - k - 1))
        for k in range(depth)
        if len(times) > k + 1
    ]
    assert d.vector() == expected
    assert all(a <= b for a, b in itertools.pairwise(expected))
