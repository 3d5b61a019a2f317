"""Shrink a failing schedule to the fewest deviations from the default that still fail.

A schedule is the option taken at each choice point; what matters is where it
departs from the default. Every subset of the failure's deviations is tried,
smallest first, as a prefix of choices (the others back to option 0; past the
prefix the default): the first one that fails again is kept, with its own (perhaps
different) deviations, and shrunk again until nothing smaller fails.
"""

from __future__ import annotations

from itertools import combinations

from yamabico.explore.run import Run, Target, run_once
from yamabico.kernel import Choice

MAX_TRIES = 200  # runs a shrink may spend


def _default(choice: Choice, i: int) -> int:
    return 0


def prefix_of(deviations: tuple[tuple[int, int], ...]) -> list[int]:
    """The shortest prefix of choices that makes these deviations."""
    if not deviations:
        return []
    picks = [0] * (max(i for i, _ in deviations) + 1)
    for i, option in deviations:
        picks[i] = option
    return picks


def shrink(target: Target, failure: Run) -> tuple[Run, int]:
    """The failing run with the fewest deviations found from ``failure``; runs spent."""
    best = failure
    tries = 0
    improved = True
    while improved and tries < MAX_TRIES:
        improved = False
        devs = best.deviations
        for size in range(len(devs)):
            for subset in combinations(devs, size):
                tries += 1
                out = Run.of(run_once(target, prefix_of(subset), _default))
                if out.failed and len(out.deviations) < len(best.deviations):
                    best, improved = out, True
                    break
                if tries >= MAX_TRIES:
                    return best, tries
            if improved:
                break
    return best, tries
