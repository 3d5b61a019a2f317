"""The textbook cases, run through the kernel and checked against their published answers.

Each task set is given as (C, T) in units of 1 ms, highest priority first, and run as
alarm-driven processes with ``Compute`` bodies (``helpers.periodic``). At boot every
process is activated at once: a synchronous release, the critical instant of Liu and
Layland, so the first job of each process sees the worst case the analysis bounds.
With the zero-overhead costs (``BARE``: 3 us of SVCs a job, no context switch) a
response is the textbook value plus 3 us for each job in its busy window.
"""

from __future__ import annotations

from response_time_analysis.model import MinimumSeparationVector

from tests.timing.helpers import UNIT_US, job_cost, run_set
from yamabico.kernel import CostModel
from yamabico.timing import Declared, TimingSpec, timing
from yamabico.timing.report import MISSED, OK, UNSCHEDULABLE, VIOLATION
from yamabico.timing.rta import TaskModel, analyse_pu
from yamabico.trace.events import MsgDeliver, State

#: Burns and Wellings, "Real-Time Systems and Programming Languages", the response-time
#: example: a (C 3, T 7), b (3, 12), c (5, 20) with R = 3, 6, 20. By hand, for c:
#: w = 5 + 3 ceil(w/7) + 3 ceil(w/12): 11, 14, 17, 20, 20 (the fixed point).
BURNS_WELLINGS = [(3, 7), (3, 12), (5, 20)]
BURNS_WELLINGS_R = [3, 6, 20]
#: Joseph and Pandya's recurrence on (1, 4), (2, 6), (3, 10) (U = 0.883, above the Liu and
#: Layland bound 0.780 for three tasks, yet schedulable): R = 1, 3, 10. For the last,
#: w = 3 + ceil(w/4) + 2 ceil(w/6): 6, 8, 9, 10, 10.
JOSEPH_PANDYA = [(1, 4), (2, 6), (3, 10)]
JOSEPH_PANDYA_R = [1, 3, 10]


def jobs_in_window(r_units: int, tasks: list[tuple[int, int]], i: int) -> int:
    """How many jobs of tasks 0..i are released in [0, R): each adds 3 us of SVCs."""
    return sum(-(-r_units // t) for _, t in tasks[: i + 1])


def check_textbook(tasks: list[tuple[int, int]], published: list[int]) -> None:
    run = run_set(tasks)
    for i, r_units in enumerate(published):
        p = run.proc(f"T{i + 1}")
        expected = r_units * UNIT_US + 3 * jobs_in_window(r_units, tasks, i)
        assert p.bound_us == expected, (p.name, p.bound_us, expected)
        # the critical instant is reached at boot: the observed worst is the bound
        assert p.resp_max_us == p.bound_us, (p.name, p.resp_max_us, p.bound_us)
        assert p.verdict == OK and p.model == "declared"


def test_burns_wellings_response_times_are_reached_at_the_critical_instant() -> None:
    check_textbook(BURNS_WELLINGS, BURNS_WELLINGS_R)


def test_joseph_pandya_response_times_are_reached_at_the_critical_instant() -> None:
    check_textbook(JOSEPH_PANDYA, JOSEPH_PANDYA_R)


def test_the_worst_job_is_the_boot_job_at_the_critical_instant() -> None:
    run = run_set(BURNS_WELLINGS)
    boots = {e.pid: e.seq for e in run.events if isinstance(e, State) and e.from_ is None}
    for i in range(3):
        assert run.proc(f"T{i + 1}").resp_max_seq == boots[i + 1]


def test_later_jobs_stay_below_the_bound() -> None:
    run = run_set(BURNS_WELLINGS, until_units=400)
    for p in run.report.processes:
        assert p.jobs > 10
        assert p.resp_p99_us is not None and p.bound_us is not None
        assert p.resp_p99_us <= p.bound_us
        assert p.slack_us == 0


def test_liu_layland_harmonic_set_at_full_utilisation_is_schedulable() -> None:
    """(1, 2), (2, 4): U = 1 with harmonic periods, schedulable under rate monotonic;
    with the 3 us of SVCs a job it is just over 100 %: no bound."""
    run = run_set([(1, 2), (2, 4)], until_units=40)
    assert run.proc("T1").verdict == OK
    assert run.proc("T2").verdict == UNSCHEDULABLE
    assert run.proc("T2").bound_us is None


def test_liu_layland_bound_is_sufficient_not_necessary() -> None:
    """Two tasks under the bound 2(sqrt 2 - 1) = 0.828 (U = 0.75): R = 1, 3 by hand."""
    run = run_set([(1, 4), (2, 4)], until_units=80)
    assert [run.proc(n).bound_us for n in ("T1", "T2")] == [1003, 3006]
    assert all(p.verdict == OK for p in run.report.processes)


def test_a_set_over_the_deadline_misses_it_at_the_critical_instant() -> None:
    """(2, 5), (4, 7), U = 0.971: w = 4 + 2 ceil(w/5): 6, 8, 8 > D = 7.

    The second job of T2 is released before the first ends (R > T): later jobs merge
    into busy periods of T2, judged against the busy window L."""
    run = run_set([(2, 5), (4, 7)], until_units=70, deadlines=[5, 7])
    t2 = run.proc("T2")
    assert t2.bound_us // UNIT_US == 8
    assert t2.merged > 0 and t2.resp_max_us <= t2.busy_bound_us
    assert t2.verdict == OK
    assert t2.deadline_verdict == MISSED and t2.deadline_seq == t2.resp_max_seq
    assert run.proc("T1").deadline_verdict == "met"
    assert not run.report.ok


def test_overload_has_no_bound() -> None:
    """(3, 5), (3, 6): U = 1.1, the busy window never ends."""
    run = run_set([(3, 5), (3, 6)], until_units=60)
    assert run.proc("T2").verdict == UNSCHEDULABLE


def test_a_planted_overrun_is_a_violation_at_the_right_seq() -> None:
    """The lowest-priority process computes 2 ms longer than declared in its 6th job."""
    run = run_set(BURNS_WELLINGS, until_units=200, overrun={5: 2 * UNIT_US})
    p = run.proc("T3")
    assert p.verdict == VIOLATION
    # the job that overran: the 6th release of T3 (boot is the first)
    releases = [
        e.seq
        for e in run.events
        if (isinstance(e, State) and e.from_ is None and e.pid == 3)
        or (isinstance(e, MsgDeliver) and e.pid == 3)
    ]
    assert p.verdict_seq == releases[5]
    assert p.exec_max_seq == releases[5]
    assert "declared WCET" in p.why
    # the repaired run: the same set without the overrun passes
    assert run_set(BURNS_WELLINGS, until_units=200).proc("T3").verdict == OK


def test_the_6809_cost_model_bounds_every_observed_response() -> None:
    """With the default costs (context switch 30 us) the bound covers every job and the
    highest priority reaches it. Lower down it is pessimistic: the analysis charges a
    switch to every interfering job, and the processes' alarms, re-armed late because
    of interference, release them less often than the minimum inter-arrival time."""
    costs = CostModel()
    for tasks in (BURNS_WELLINGS, JOSEPH_PANDYA):
        run = run_set(tasks, costs=costs, until_units=400)
        for i, p in enumerate(run.report.processes):
            assert p.verdict == OK, (p.name, p.why)
            assert p.resp_max_us is not None and p.bound_us is not None
            assert p.exec_max_us is not None
            assert p.resp_max_us <= p.bound_us
            assert p.exec_max_us <= tasks[i][0] * UNIT_US + job_cost(costs)
        top = run.proc("T1")
        assert top.resp_max_us == top.bound_us == tasks[0][0] * UNIT_US + job_cost(costs)


def test_observed_models_are_marked_and_not_guarantees() -> None:
    run = run_set(BURNS_WELLINGS, declare=False, until_units=200)
    for p in run.report.processes:
        assert p.model == "observed" and p.why == "observed, not a guarantee"
        assert p.resp_max_us is not None and p.bound_us is not None
        assert p.resp_max_us <= p.bound_us


def test_releases_faster_than_declared_are_a_violation_at_the_delivery() -> None:
    """T1 is released every 7 ms; declared every 10 ms, the log contradicts the model."""
    run = run_set(BURNS_WELLINGS, until_units=60)
    wrong = TimingSpec(
        {"T1": Declared(wcet_us=3 * UNIT_US + 3, min_interarrival_us=10 * UNIT_US)},
        switch_us={"cpu": 0},
    )
    t1 = next(p for p in timing(run.events, wrong).processes if p.name == "T1")
    assert t1.verdict == VIOLATION and "its arrivals allow" in t1.why
    alarms = [e for e in run.events if isinstance(e, MsgDeliver) and e.pid == 1]
    assert t1.verdict_seq == alarms[1].seq  # the second alarm, 7 ms after the first


def test_overload_counts_every_switch_of_an_observed_arrival_curve() -> None:
    """An observed curve of k + 1 jobs in dmin[k - 1] causes k switches there, not one:
    with them the PU is over 100 % and no busy window ends (without them the check let
    pyRTA search a busy window that never ends up to its horizon)."""
    curve = [1_000, 2_000, 3_000, 4_000]
    models = [
        TaskModel("hi", "cpu", 2, 500, MinimumSeparationVector(list(curve)), "observed"),
        TaskModel("lo", "cpu", 1, 490, MinimumSeparationVector(list(curve)), "observed"),
    ]
    assert analyse_pu(models, switch_us=20) == {"hi": (500, 500), "lo": None}
    assert analyse_pu(models, switch_us=0)["lo"] is not None  # 99 % without switches
