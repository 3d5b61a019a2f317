"""A Dask cluster on 127.0.0.1 runs the same units as one process and gives the same
merged results: the engine's order, a fuzz campaign, a fleet audit."""

from __future__ import annotations

import functools
from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.cli.test_verify_cli import write
from tests.fleet.test_engine import _fail_on_three, _square_slowly
from tests.verify.builder import baseline, find, replace
from yamabico.cli.audits import audit_each, audit_path
from yamabico.errors import YamabicoError
from yamabico.fleet import SerialEngine, open_engine
from yamabico.fleet.cluster import DaskEngine, local_size
from yamabico.fuzz.campaign import CampaignConfig
from yamabico.fuzz.slices import SLICE_EXAMPLES, run_slices

pytest.importorskip("distributed")


@pytest.fixture(scope="module")
def cluster() -> Iterator[DaskEngine]:
    engine = open_engine(cluster="local:2")
    assert isinstance(engine, DaskEngine)
    with engine:
        yield engine


def test_the_cluster_gives_results_in_the_units_order_and_raises_at_the_failing_one(
    cluster: DaskEngine,
) -> None:
    assert cluster.workers == 2 and cluster.scheduler.startswith("tcp://127.0.0.1:")
    assert list(cluster.map(_square_slowly, range(12))) == [n * n for n in range(12)]
    results = cluster.map(_fail_on_three, range(10))
    assert [next(results) for _ in range(3)] == [0, 1, 2]
    with pytest.raises(ValueError, match="unit 3 failed"):
        next(results)


def test_a_campaign_on_the_cluster_merges_to_the_serial_one(cluster: DaskEngine) -> None:
    config = CampaignConfig(examples=SLICE_EXAMPLES + 10, seed=5)
    with SerialEngine() as serial:
        expected, _ = run_slices(config, serial)
    got, done = run_slices(config, cluster)
    assert len(done) == 2
    assert got.examples == expected.examples and got.found_at == expected.found_at
    assert got.coverage == expected.coverage


def test_a_fleet_audit_on_the_cluster_is_the_serial_one(
    cluster: DaskEngine, tmp_path: Path
) -> None:
    events = baseline()
    logs = [write(tmp_path / f"g{i}.mcap", events) for i in range(3)]
    logs.insert(
        1, write(tmp_path / "b.mcap", replace(events, find(events, "msg_send", msg=2), len=3))
    )
    logs.append(tmp_path / "missing.mcap")
    audit = functools.partial(audit_path, window_ms=1000, only=None)
    serial = [e.to_dict() for e in audit_each(logs, audit, True)]
    remote = [e.to_dict() for e in audit_each(logs, audit, True, cluster)]
    assert remote == serial
    assert [e["ok"] for e in serial] == [True, False, True, True, False]


@pytest.mark.parametrize("address", ["local:0", "local:x"])
def test_a_bad_local_size_is_a_usage_error(address: str) -> None:
    with pytest.raises(YamabicoError, match="local:N"):
        local_size(address, 2)


def test_an_exploration_on_the_cluster_finds_what_one_process_finds(cluster: DaskEngine) -> None:
    from tests.explore.races import two_senders
    from yamabico.explore import Limits, dfs

    limits = Limits(max_deviations=2, keep_going=True)
    one = dfs(two_senders(700), limits)
    on_cluster = dfs(two_senders(700), limits, engine=cluster)
    assert on_cluster.units > 1  # it was cut
    assert on_cluster.found() == one.found()


def test_many_short_units_in_runs_keep_their_order_and_their_errors_place(
    cluster: DaskEngine,
) -> None:
    assert list(cluster.map(abs, range(-300, 0))) == list(range(300, 0, -1))
    results = cluster.map(_fail_late, range(300))
    assert [next(results) for _ in range(250)] == list(range(250))
    with pytest.raises(ValueError, match="unit 250 failed"):
        next(results)


def _fail_late(n: int) -> int:
    if n == 250:
        raise ValueError("unit 250 failed")
    return n
