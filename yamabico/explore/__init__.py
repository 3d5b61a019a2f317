"""Exploration: every schedule and every declared fault of a machine, by re-execution.

The kernel asks a chooser at each choice point (``yamabico.kernel.choice``); this
package drives that seam: ``dfs`` (sleep sets, bounded by deviations from the
default schedule), ``random`` and ``pct`` runs, each run audited by the verifier,
failures shrunk and written as counterexamples. See docs/explore.md.
"""

from __future__ import annotations

from yamabico.explore.run import Outcome, Run, Target, run_once
from yamabico.explore.search import STRATEGIES, Limits, Stats, dfs, sample
from yamabico.explore.shrink import shrink

__all__ = [
    "STRATEGIES",
    "Limits",
    "Outcome",
    "Run",
    "Stats",
    "Target",
    "dfs",
    "run_once",
    "sample",
    "shrink",
]
