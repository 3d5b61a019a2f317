"""Timing: jobs and response times observed in a log, and the bound a response-time
analysis gives (``response-time-analysis``, the analyses verified by PROSA).

Like the verifier it reads only the trace (``yamabico.trace``)::

    from yamabico.timing import timing_log
    report = timing_log("logs/maze-s0.mcap")
    assert report.ok, report.violations
"""

from __future__ import annotations

from yamabico.timing.api import deriver_for, report_of, timing, timing_log
from yamabico.timing.declared import ChainSpec, Declared, TimingError, TimingSpec, spec_from_text
from yamabico.timing.jobs import Job, JobDeriver
from yamabico.timing.report import ChainResult, ProcessResult, TimingReport

__all__ = [
    "ChainResult",
    "ChainSpec",
    "Declared",
    "Job",
    "JobDeriver",
    "ProcessResult",
    "TimingError",
    "TimingReport",
    "TimingSpec",
    "deriver_for",
    "report_of",
    "spec_from_text",
    "timing",
    "timing_log",
]
