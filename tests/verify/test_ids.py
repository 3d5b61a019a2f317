"""The used-id runs answer as a set of every id would, in one run for ids in order."""

from __future__ import annotations

import itertools

from hypothesis import given
from hypothesis import strategies as st

from yamabico.verify.ids import UsedIds


@given(st.lists(st.integers(min_value=-50, max_value=50), max_size=200))
def test_used_ids_answer_as_a_set_would(ids: list[int]) -> None:
    used, seen = UsedIds(), set()
    for i in ids:
        assert used.add(i) == (i not in seen)
        seen.add(i)
    runs = list(zip(used.starts, used.ends, strict=True))
    assert {i for a, b in runs for i in range(a, b)} == seen
    # sorted, disjoint and never touching: as few runs as the ids allow
    assert all(b1 < a2 for (_a1, b1), (a2, _b2) in itertools.pairwise(runs))
    assert all(a < b for a, b in runs)


def test_ids_in_order_take_one_run() -> None:
    used = UsedIds()
    assert all(used.add(i) for i in range(1, 100_001))
    assert len(used) == 1 and not used.add(50_000)


def test_a_gap_filled_merges_two_runs() -> None:
    used = UsedIds()
    for i in (1, 2, 4, 5):
        used.add(i)
    assert len(used) == 2
    assert used.add(3) and len(used) == 1 and (used.starts, used.ends) == ([1], [6])
