"""The timing report: per process and per chain, what was observed, the bound, the verdict."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any, Final

OK: Final = "ok"
VIOLATION: Final = "VIOLATION"  # observed > bound: the model or the kernel is wrong
UNSCHEDULABLE: Final = "unschedulable"  # no bound: the busy window diverges
NO_MODEL: Final = "no-model"  # not enough data to build a model
MET: Final = "met"
MISSED: Final = "MISSED"
OBSERVED_NOTE: Final = "observed, not a guarantee"


@dataclass(slots=True)
class ProcessResult:
    """One process: its jobs, its model, its bound, and the verdicts."""

    pu: str
    pid: int
    name: str
    priority: int
    jobs: int
    merged: int  # messages processed by a job they did not release
    exec_max_us: int | None
    exec_max_seq: int | None  # release seq of the job with the longest execution
    exec_p99_us: int | None
    preemptions_max: int
    dmin_us: list[int]  # delta-min vector of the releases
    period_us: tuple[int, int, int] | None  # (mean, min, max) of an alarm-driven process
    resp_max_us: int | None
    resp_max_seq: int | None  # release seq of the worst job
    resp_max_end_seq: int | None
    resp_p99_us: int | None
    open_age_us: int | None  # a job still open when the log ends
    model: str  # "declared", "observed" or "" (no model)
    wcet_us: int | None  # the WCET the analysis used
    arrival: str  # the arrival model the analysis used
    bound_us: int | None  # response-time bound R of a job of one message
    busy_bound_us: int | None  # busy-window bound L: of a job that merged several messages
    slack_us: int | None  # bound - observed max
    verdict: str
    verdict_seq: int | None = None
    why: str = ""
    deadline_us: int | None = None
    deadline_verdict: str | None = None
    deadline_seq: int | None = None


@dataclass(slots=True)
class ChainResult:
    """One end-to-end chain."""

    path: list[str]
    instances: int
    lat_max_us: int | None
    lat_max_seq: int | None
    lat_p99_us: int | None
    hop_max_us: list[int | None]
    model: str
    bound_us: int | None
    verdict: str
    why: str = ""
    verdict_seq: int | None = None
    deadline_us: int | None = None
    deadline_verdict: str | None = None


@dataclass(slots=True)
class TimingReport:
    """Everything ``yamabico timing`` prints."""

    path: str
    events: int
    complete: bool
    problem: str | None
    processes: list[ProcessResult] = field(default_factory=list)
    chains: list[ChainResult] = field(default_factory=list)
    iterations: int = 0  # of the holistic fixed point

    @property
    def violations(self) -> list[str]:
        """What makes the run fail: an exceeded bound or a missed declared deadline."""
        out: list[str] = []
        for p in self.processes:
            if p.verdict == VIOLATION:
                out.append(f"{p.pu}/{p.name}: {p.why} (seq {p.verdict_seq})")
            if p.deadline_verdict == MISSED:
                out.append(f"{p.pu}/{p.name}: missed its deadline (seq {p.deadline_seq})")
        for c in self.chains:
            if c.verdict == VIOLATION:
                out.append(f"{'->'.join(c.path)}: {c.why} (seq {c.verdict_seq})")
            if c.deadline_verdict == MISSED:
                out.append(f"{'->'.join(c.path)}: missed its deadline (seq {c.lat_max_seq})")
        return out

    @property
    def ok(self) -> bool:
        """No bound exceeded and no declared deadline missed."""
        return not self.violations

    def to_json_obj(self) -> dict[str, Any]:
        """The report as plain JSON values."""
        return {
            "path": self.path,
            "events": self.events,
            "complete": self.complete,
            "problem": self.problem,
            "ok": self.ok,
            "violations": self.violations,
            "holistic_iterations": self.iterations,
            "processes": [asdict(p) for p in self.processes],
            "chains": [asdict(c) for c in self.chains],
        }
