"""A fuzz campaign in slices: units of work for an engine, merged as one campaign.

A campaign of N examples is cut into slices of :data:`SLICE_EXAMPLES` examples;
slice ``i`` is a campaign of its own (:func:`~yamabico.fuzz.campaign.run_campaign`)
with the seed :func:`slice_seed` derives from the campaign's seed and ``i`` (slice 0
keeps the campaign's seed, so a campaign of one slice is what it always was).
The slices do not depend on the number of workers, and their results are merged
in slice order (:func:`merge`): the examples up to and including the first
failing slice, their coverage added up, that slice's shrunk counterexample. So
``--workers 8``, ``--cluster`` and ``--workers 1`` give the same campaign, the
same report and the same counterexample; slices after the first failure are
cancelled or dropped, as a serial run would never have run them.

Each slice is one row of the seed ledger (:mod:`yamabico.fleet.ledger`); with
``--resume`` the slices that passed before, on the same code and configuration,
are skipped.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import time
import warnings
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Final

from hypothesis.errors import HypothesisDeprecationWarning

from yamabico.fleet import Engine
from yamabico.fleet.examples import open_store
from yamabico.fuzz.campaign import CampaignConfig, CampaignResult, run_campaign
from yamabico.fuzz.coverage import Coverage

#: Examples per slice: enough for Hypothesis to steer and shrink within a slice,
#: few enough that 200 examples keep two workers busy.
SLICE_EXAMPLES: Final = 50
COMMAND: Final = "fuzz"


def slice_seed(seed: int, index: int) -> int:
    """The seed of slice ``index`` of the campaign ``seed`` (slice 0: the seed itself)."""
    if index == 0:
        return seed
    digest = hashlib.sha256(f"yamabico fuzz slice {seed} {index}".encode()).digest()
    return int.from_bytes(digest[:8], "big")


@dataclass(frozen=True, slots=True)
class Slice:
    """One unit of a campaign: a campaign of its own, with its own seed."""

    index: int
    config: CampaignConfig  # examples and seed of this slice
    examples_db: tuple[str, ...] = ()  # stores of failing examples shared by all slices

    @property
    def unit(self) -> str:
        """The slice as the ledger names it: the seed that replays it, and its size."""
        return f"seed {self.config.seed} examples {self.config.examples}"


@dataclass(slots=True)
class SliceResult:
    """A slice's campaign and how long it took on its worker."""

    slice: Slice
    result: CampaignResult
    duration_s: float


def cut(config: CampaignConfig, *, examples_db: tuple[str, ...] = ()) -> list[Slice]:
    """The campaign's slices, in order."""
    out = []
    for index, start in enumerate(range(0, config.examples, SLICE_EXAMPLES)):
        size = min(SLICE_EXAMPLES, config.examples - start)
        sub = dataclasses.replace(config, examples=size, seed=slice_seed(config.seed, index))
        out.append(Slice(index, sub, examples_db))
    return out


def config_hash(config: CampaignConfig) -> str:
    """What shapes a campaign's runs, but its seed and size (hex, 16 digits)."""
    shape = {
        "slice_examples": SLICE_EXAMPLES,
        "max_events": config.max_events,
        "gen": dataclasses.asdict(config.gen),
        "invariants": list(config.invariants),
        "model": config.model,
        "props": [[p.name, p.text] for p in config.props],
    }
    text = json.dumps(shape, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def run_slice(piece: Slice) -> SliceResult:
    """Run one slice (on whichever worker the engine gives it to)."""
    database = open_store(piece.examples_db)  # opened here: a Redis client is not picklable
    start = time.perf_counter()
    with warnings.catch_warnings():
        # On a Dask worker, the worker's own threads draw from the global ``random``
        # while a machine is generated; Hypothesis notices the global state moved and
        # warns that a strategy used it. None of ours does (the same slice gives the
        # same examples on any engine, which the tests check).
        warnings.simplefilter("ignore", HypothesisDeprecationWarning)
        result = run_campaign(piece.config, database=database)
    return SliceResult(piece, result, time.perf_counter() - start)


def merge(
    config: CampaignConfig, results: Sequence[SliceResult], *, resumed: int = 0
) -> CampaignResult:
    """The campaign the slices make, in slice order, up to the first failing one."""
    coverage = Coverage()
    merged = CampaignResult(config, resumed, 0.0, coverage, resumed=resumed)
    for r in results:
        part = r.result
        coverage.merge(part.coverage)
        if part.failure is not None and part.found_at is not None:
            merged.failure = part.failure
            merged.found_at = merged.examples + part.found_at
            merged.shrinks = part.shrinks
            merged.examples += part.examples
            break
        merged.examples += part.examples
    return merged


def run_slices(
    config: CampaignConfig,
    engine: Engine,
    *,
    skip: frozenset[str] = frozenset(),
    examples_db: tuple[str, ...] = (),
    on_slice: Callable[[SliceResult], None] | None = None,
) -> tuple[CampaignResult, list[SliceResult]]:
    """Run the campaign's slices on ``engine``; its merged result and the slices run.

    ``skip``: the units (:attr:`Slice.unit`) that passed before (``--resume``):
    counted as passed, not run. ``on_slice`` sees each slice's result in slice
    order, as it arrives (the ledger's row, a progress bar). Stops at the first
    failing slice.
    """
    start = time.perf_counter()
    pieces = cut(config, examples_db=examples_db)
    todo = [p for p in pieces if p.unit not in skip]
    resumed = sum(p.config.examples for p in pieces if p.unit in skip)
    done: list[SliceResult] = []
    results: Iterator[SliceResult] = engine.map(run_slice, todo)
    try:
        for r in results:
            done.append(r)
            if on_slice is not None:
                on_slice(r)
            if r.result.failure is not None:
                break
    finally:
        close = getattr(results, "close", None)
        if close is not None:
            close()  # cancels the slices still in flight
    merged = merge(config, done, resumed=resumed)
    merged.elapsed_s = time.perf_counter() - start
    return merged, done
