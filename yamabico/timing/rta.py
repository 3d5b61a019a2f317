"""Fixed-priority preemptive response-time analysis per PU, with the RCS cost model.

The analysis itself is ``response-time-analysis`` (pyRTA: the busy-window analyses
verified in Coq by the PROSA project). This module maps RCS onto it:

- one PU is one ideal uniprocessor; a process is a task; its priority is RCS's
  ("the highest priority one is selected to be in running state"), higher first;
- fully preemptive: "there is a running one which has a higher priority" preempts at
  once, and an SVC's cost is preemptible like ``Compute`` (docs/kernel.md);
- equal priorities run FIFO in RCS; pyRTA counts every other task of equal priority
  as interference, which covers FIFO;
- the context switch: RCS charges ``switch_us`` to the process switched in. A job's
  own first dispatch is in its WCET; the resumption of a job it preempted is charged
  to each *interfering* job: ``C_j + switch_us`` in the analysis of another task.

Discussion: pyRTA's ``Task`` is a value (dataclass equality), and its FP analysis
drops "the task under analysis" by equality; two processes with the same parameters
would drop each other. ``_Named`` adds the process's name to the value.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import Final, Literal, TypeAlias

from response_time_analysis import fp
from response_time_analysis.model import (
    WCET,
    FullyPreemptive,
    IdealProcessor,
    MinimumSeparationVector,
    Periodic,
    PeriodicWithJitter,
    Priority,
    Sporadic,
    Task,
    taskset,
)

Arrival: TypeAlias = Periodic | PeriodicWithJitter | Sporadic | MinimumSeparationVector
Source: TypeAlias = Literal["declared", "observed"]
HORIZON_FACTOR: Final = 1000  # give up on a busy window this many periods long


@dataclass(frozen=True)
class _Named(Task):
    name: str = ""


@dataclass(frozen=True, slots=True)
class TaskModel:
    """The timing model of one process: declared in the scenario or taken from the log."""

    name: str
    pu: str
    priority: int
    wcet_us: int
    arrival: Arrival
    source: Source
    deadline_us: int | None = None
    per_message: bool = True  # arrivals count messages (declared), not jobs (observed)

    def job_rate(self) -> Fraction | None:
        """An upper bound on the long-run rate of its jobs [1/us], exact; None when
        unbounded."""
        a = self.arrival
        if isinstance(a, Periodic | PeriodicWithJitter):
            return Fraction(1, a.period)
        if isinstance(a, Sporadic):
            return Fraction(1, a.mit)
        # k + 1 jobs take at least dmin[k - 1], so at most k per dmin[k - 1] in the long
        # run, for every k: the least of these (none: every window seen had no length)
        rates = [Fraction(k + 1, gap) for k, gap in enumerate(a.dmin) if gap > 0]
        return min(rates) if rates else None

    def span(self) -> int:
        """A time scale of the arrivals [us]: the period, or the vector's last window."""
        a = self.arrival
        if isinstance(a, Periodic | PeriodicWithJitter):
            return a.period + getattr(a, "jitter", 0)
        if isinstance(a, Sporadic):
            return a.mit
        return max(1, a.dmin[-1])


def with_jitter(model: TaskModel, jitter_us: int) -> TaskModel:
    """The model with ``jitter_us`` more release jitter (holistic analysis)."""
    a = model.arrival
    if isinstance(a, PeriodicWithJitter):
        period, jitter_us = a.period, a.jitter + jitter_us
    elif isinstance(a, Periodic):
        period = a.period
    elif isinstance(a, Sporadic):
        period = a.mit
    else:
        return model  # an observed arrival curve already shows the jitter there was
    new: Arrival = PeriodicWithJitter(period, jitter_us) if jitter_us else Periodic(period)
    return TaskModel(
        model.name,
        model.pu,
        model.priority,
        model.wcet_us,
        new,
        model.source,
        model.deadline_us,
        model.per_message,
    )


Bound: TypeAlias = tuple[int, int] | None  # (response-time bound R, busy-window bound L) [us]


def analyse_pu(models: Sequence[TaskModel], switch_us: int) -> dict[str, Bound]:
    """The bounds of every task of one PU (None: the busy window diverges)."""
    out: dict[str, Bound] = {}
    for tua in models:
        hep = [m for m in models if m.priority >= tua.priority]
        rates = [m.job_rate() for m in hep]
        # each interfering job costs its WCET and the switch back to the job it preempted
        load = sum(
            (
                r * (m.wcet_us + (0 if m is tua else switch_us))
                for m, r in zip(hep, rates, strict=True)
                if r
            ),
            Fraction(0),
        )
        if any(r is None for r in rates) or load > 1:
            out[tua.name] = None  # over 100 %: no level-i busy window ends
            continue
        tasks = [
            _Named(
                m.arrival,
                FullyPreemptive(WCET(m.wcet_us + (0 if m is tua else switch_us))),
                None,
                Priority(m.priority),
                name=m.name,
            )
            for m in models
        ]
        under = tasks[models.index(tua)]
        horizon = HORIZON_FACTOR * max(m.span() for m in hep)
        sol = fp.rta(taskset(tasks), under, IdealProcessor(), horizon=horizon)
        r, busy = sol.response_time_bound, sol.busy_window_bound
        out[tua.name] = None if r is None or busy is None else (r, busy)
    return out
