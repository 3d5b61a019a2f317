"""Failing examples shared through folders and Redis servers (``fuzz --examples-db``).

The Redis server is fakeredis's TCP server on 127.0.0.1: the real client and the
real protocol, with no server to install.
"""

from __future__ import annotations

import socket
import threading
from collections.abc import Iterator
from pathlib import Path

import fakeredis
import pytest
import redis

from tests.cli.test_verify_cli import run
from tests.fuzz.helpers import plant
from yamabico.fleet import SerialEngine
from yamabico.fleet.examples import (
    REDIS_KEY_PREFIX,
    ExamplesStoreError,
    check_store,
    is_redis,
    open_store,
)
from yamabico.fuzz.campaign import CampaignConfig, run_campaign
from yamabico.fuzz.slices import SLICE_EXAMPLES, run_slices


@pytest.fixture
def redis_url() -> Iterator[str]:
    """A Redis server on 127.0.0.1 for the length of one test."""
    server = fakeredis.TcpFakeServer(("127.0.0.1", 0))
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    host, port = server.server_address[0], server.server_address[1]
    try:
        yield f"redis://{host!s}:{port}/0"
    finally:
        server.shutdown()
        server.server_close()


def _keys(url: str) -> list[bytes]:
    client = redis.Redis.from_url(url)
    try:
        return sorted(
            k if isinstance(k, bytes) else k.encode() for k in client.keys(REDIS_KEY_PREFIX + b"*")
        )
    finally:
        client.close()


def _closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port: int = s.getsockname()[1]
    return port  # closed again: nothing listens there


def test_a_store_is_redis_only_by_its_url_scheme() -> None:
    assert is_redis("redis://cache:6379/0") and is_redis("rediss://cache:6380/1")
    assert is_redis("unix:///run/redis.sock")
    assert not is_redis("redis") and not is_redis("examples/redis:6379")
    assert not is_redis("/tmp/examples") and not is_redis("redis:6379")


def test_a_failure_saved_in_redis_is_replayed_first_by_another_seed(
    redis_url: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    plant(monkeypatch, "buffer-not-freed")
    stores = (check_store(redis_url),)
    config = CampaignConfig(examples=SLICE_EXAMPLES, seed=0)
    with SerialEngine() as engine:
        found, _ = run_slices(config, engine, examples_db=stores)
    assert found.failure is not None and (found.found_at or 0) > 1
    assert _keys(redis_url)  # the worker's failure is on the server
    other = CampaignConfig(examples=SLICE_EXAMPLES, seed=12345)
    with SerialEngine() as engine:
        again, _ = run_slices(other, engine, examples_db=stores)
    assert again.found_at == 1
    assert again.failure is not None and again.failure.failed == found.failure.failed
    # Without the server, the same seed has to find it on its own.
    assert run_campaign(other).found_at != 1


def test_several_stores_get_every_example_and_any_one_replays_it(
    redis_url: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    plant(monkeypatch, "buffer-not-freed")
    folder = tmp_path / "examples"
    both = (check_store(str(folder)), check_store(redis_url))
    with SerialEngine() as engine:
        found, _ = run_slices(
            CampaignConfig(examples=SLICE_EXAMPLES, seed=0), engine, examples_db=both
        )
    assert found.failure is not None
    assert any(p.is_file() for p in folder.rglob("*")) and _keys(redis_url)
    # Each store alone now holds the failure: a worker reading only one replays it first.
    for one in ((str(folder),), (redis_url,)):
        other = CampaignConfig(examples=SLICE_EXAMPLES, seed=777)
        with SerialEngine() as engine:
            again, _ = run_slices(other, engine, examples_db=one)
        assert again.found_at == 1, one


def test_no_store_is_no_database_and_one_store_is_itself(tmp_path: Path) -> None:
    assert open_store(()) is None
    from hypothesis.database import DirectoryBasedExampleDatabase, MultiplexedDatabase

    assert isinstance(open_store((str(tmp_path),)), DirectoryBasedExampleDatabase)
    assert isinstance(open_store((str(tmp_path), str(tmp_path / "b"))), MultiplexedDatabase)


def test_a_redis_server_that_does_not_answer_is_refused_before_any_work() -> None:
    url = f"redis://127.0.0.1:{_closed_port()}/0"
    with pytest.raises(ExamplesStoreError, match="no Redis server answers"):
        check_store(url)


@pytest.mark.parametrize(
    "spec, reason",
    [
        ("redis://127.0.0.1:{port}/0", "no Redis server answers"),
        ("redis://127.0.0.1:notaport/0", "--examples-db redis://127.0.0.1:notaport/0: "),
    ],
)
def test_a_bad_redis_store_is_one_error_line_and_exit_2(
    spec: str, reason: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    url = spec.format(port=_closed_port())
    args = ["fuzz", "--examples", "5", "--out", str(tmp_path), "--examples-db", url]
    code, out, err = run(args, capsys)
    assert (code, out) == (2, "")
    assert err.startswith("error: --examples-db ") and err.count("\n") == 1 and reason in err


def test_the_command_shares_through_redis(
    redis_url: str,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    plant(monkeypatch, "buffer-not-freed")
    args = ["fuzz", "--json", "--workers", "1", "--examples", "20", "--examples-db", redis_url]
    code, out, _ = run([*args, "--out", str(tmp_path / "a")], capsys)
    assert code == 1 and '"failure"' in out and _keys(redis_url)
