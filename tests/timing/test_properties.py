"""For every task set the kernel runs, no observed response exceeds its bound."""

from __future__ import annotations

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from response_time_analysis.model import Periodic

from tests.timing.helpers import BARE, run_set
from yamabico.kernel import CostModel
from yamabico.timing.report import NO_MODEL, OK, UNSCHEDULABLE, VIOLATION
from yamabico.timing.rta import TaskModel, analyse_pu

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
    """Random examples: declared as a scenario would (WCET, and T - switch_us apart:
    the alarm is relative, ``alarm_separation_us``), or observed from the run itself
    (a job still open at the end counted in its WCET)."""
    run = run_set(tasks, costs=costs, until_units=120, declare=declare)
    for p in run.report.processes:
        assert p.verdict != VIOLATION, (tasks, p.name, p.why)
        assert p.verdict in (OK, UNSCHEDULABLE, NO_MODEL)
        if p.verdict == OK and p.bound_us is not None and p.merged == 0:
            assert p.resp_max_us is not None and p.resp_max_us <= p.bound_us


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.tuples(st.integers(1, 50), st.integers(10, 400)), min_size=1, max_size=5),
)
def test_liu_layland_any_rate_monotonic_set_under_the_bound_meets_its_deadlines(
    raw: list[tuple[int, int]],
) -> None:
    """Liu and Layland (1973): rate-monotonic priorities schedule any n tasks with
    U <= n (2^(1/n) - 1), implicit deadlines. The analysis must agree."""
    n = len(raw)
    tasks = sorted(((min(c, t), t) for c, t in raw), key=lambda ct: ct[1])
    if sum(c / t for c, t in tasks) > n * (2 ** (1 / n) - 1):
        return
    models = [
        TaskModel(f"t{i}", "cpu", 100 - i, c, Periodic(t), "declared")
        for i, (c, t) in enumerate(tasks)
    ]
    found = analyse_pu(models, switch_us=0)
    for m, (_, t) in zip(models, tasks, strict=True):
        bound = found[m.name]
        assert bound is not None and bound[0] <= t, (tasks, m.name, bound)
