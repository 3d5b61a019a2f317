"""A campaign in slices gives the same result on any engine: the merge, in slice order,
up to the first failing slice, equals the serial run."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from tests.fuzz.helpers import plant
from yamabico.cli.fuzz import result_obj
from yamabico.fleet import ProcessEngine, SerialEngine
from yamabico.fuzz.campaign import (
    CampaignConfig,
    CampaignResult,
    run_campaign,
)
from yamabico.fuzz.slices import SLICE_EXAMPLES, config_hash, cut, run_slices, slice_seed


def shape(result: CampaignResult) -> dict[str, Any]:
    obj = result_obj(result, None)
    del obj["elapsed_s"]  # wall-clock: the one field that may differ
    return obj


def test_slices_cover_the_campaign_and_slice_0_keeps_its_seed() -> None:
    pieces = cut(CampaignConfig(examples=2 * SLICE_EXAMPLES + 7, seed=11))
    assert [p.config.examples for p in pieces] == [SLICE_EXAMPLES, SLICE_EXAMPLES, 7]
    assert [p.config.seed for p in pieces] == [11, slice_seed(11, 1), slice_seed(11, 2)]
    assert len({p.config.seed for p in pieces}) == 3
    # One slice is the campaign it always was.
    (only,) = cut(CampaignConfig(examples=20, seed=4))
    assert only.config == CampaignConfig(examples=20, seed=4)


def test_the_configuration_hash_ignores_seed_and_size_but_not_the_budget() -> None:
    a = config_hash(CampaignConfig(examples=10, seed=1))
    assert a == config_hash(CampaignConfig(examples=99, seed=2))
    assert a != config_hash(CampaignConfig(examples=10, seed=1, max_events=600))


def test_a_clean_campaign_on_two_processes_merges_to_the_serial_one() -> None:
    config = CampaignConfig(examples=2 * SLICE_EXAMPLES + 10, seed=3)
    with SerialEngine() as engine:
        serial, done = run_slices(config, engine)
    with ProcessEngine(2) as engine:
        parallel, _ = run_slices(config, engine)
    assert serial.ok and len(done) == 3
    assert shape(parallel) == shape(serial)
    assert serial.coverage.runs == config.examples


def test_a_failure_is_the_first_failing_slices_whatever_the_engine(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    plant(monkeypatch, "buffer-not-freed")
    config = CampaignConfig(examples=4 * SLICE_EXAMPLES, seed=0)
    with SerialEngine() as engine:
        serial, done = run_slices(config, engine)
    with ProcessEngine(2) as engine:  # forked after the plant: the workers have the bug
        parallel, _ = run_slices(config, engine)
    assert serial.failure is not None and parallel.failure is not None
    assert parallel.failure.scenario == serial.failure.scenario
    assert shape(parallel) == shape(serial)
    # The slices after the failing one were not counted.
    first = done[-1]
    assert first.result.found_at is not None
    assert serial.examples == sum(r.result.examples for r in done)
    assert serial.found_at == serial.examples - first.result.examples + first.result.found_at


def test_resumed_slices_are_counted_as_passed_and_not_run() -> None:
    config = CampaignConfig(examples=SLICE_EXAMPLES + 5, seed=2)
    first, second = cut(config)
    with SerialEngine() as engine:
        result, done = run_slices(config, engine, skip=frozenset({first.unit}))
    assert [r.slice.unit for r in done] == [second.unit]
    assert result.resumed == SLICE_EXAMPLES and result.examples == config.examples
    assert result.coverage.runs == 5


def test_a_failure_saved_in_the_shared_examples_folder_is_replayed_first_by_another_seed(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    plant(monkeypatch, "buffer-not-freed")
    shared = tmp_path / "examples"
    config = CampaignConfig(examples=SLICE_EXAMPLES, seed=0)
    with SerialEngine() as engine:
        found, _ = run_slices(config, engine, examples_db=(str(shared),))
    assert found.failure is not None and (found.found_at or 0) > 1
    assert any(shared.rglob("*"))  # the worker's failure is in the shared folder
    # Another worker, another seed: the saved failure is its first example.
    other = CampaignConfig(examples=SLICE_EXAMPLES, seed=12345)
    with SerialEngine() as engine:
        again, _ = run_slices(other, engine, examples_db=(str(shared),))
    assert again.found_at == 1
    assert again.failure is not None and again.failure.failed == found.failure.failed
    # Without the folder, the same seed has to find it on its own.
    alone = run_campaign(other)
    assert alone.found_at is not None and alone.found_at > 1
