"""For every task set the kernel runs, no observed response exceeds its bound."""

from __future__ import annotations

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.timing.helpers import BARE, run_set
from yamabico.kernel import CostModel
from yamabico.timing.report import NO_MODEL, OK, UNSCHEDULABLE, VIOLATION

task_sets = st.lists(
    st.tuples(st.integers(1, 4), st.integers(3, 20)).filter(lambda ct: ct[0] < ct[1]),
    min_size=1,
    max_size=4,
)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(task_sets, st.sampled_from([BARE, CostModel()]), st.booleans())
def test_the_bound_covers_every_job_the_kernel_runs(
    tasks: list[tuple[int, int]], costs: CostModel, declare: bool
) -> None:
    run = run_set(tasks, costs=costs, until_units=120, declare=declare)
    for p in run.report.processes:
        assert p.verdict != VIOLATION, (tasks, p.name, p.why)
        assert p.verdict in (OK, UNSCHEDULABLE, NO_MODEL)
        if p.verdict == OK and p.bound_us is not None and p.merged == 0:
            assert p.resp_max_us is not None and p.resp_max_us <= p.bound_us
