"""Short units travel to a cluster's workers in runs; results and errors keep their place."""

from __future__ import annotations

import pytest

from yamabico.fleet.cluster import MAX_UNITS_PER_TASK, TASK_S, _apply, _run_size, _unpack


def _fail_on_three(n: int) -> int:
    if n == 3:
        raise ValueError("unit 3 failed")
    return n


def test_a_run_gives_each_units_result_in_order() -> None:
    results, elapsed_s = _apply(abs, [-1, 2, -3])
    assert list(_unpack(results)) == [1, 2, 3]
    assert elapsed_s >= 0


def test_a_failing_unit_is_raised_after_the_results_before_it_and_ends_the_run() -> None:
    results, _ = _apply(_fail_on_three, [1, 2, 3, 4, 5])
    assert len(results) == 3  # 4 and 5 were not run
    got = _unpack(results)
    assert [next(got), next(got)] == [1, 2]
    with pytest.raises(ValueError, match="unit 3 failed"):
        next(got)


def test_runs_start_with_one_unit_and_grow_to_the_task_time() -> None:
    assert _run_size(0, 0.0) == 1
    assert _run_size(10, 10 * TASK_S) == 1  # long units: one a task
    assert _run_size(100, 100 * TASK_S / 5) == 5
    assert _run_size(1000, 1e-9) == MAX_UNITS_PER_TASK
