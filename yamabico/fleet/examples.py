"""Where a campaign's failing examples are shared: folders and Redis servers.

Each ``--examples-db`` names one store: a folder (Hypothesis's
``DirectoryBasedExampleDatabase``, on a disk every worker mounts) or a Redis
server (``redis://host:port/db``, Hypothesis's ``RedisExampleDatabase``), for
workers that share no disk. Several stores make one ``MultiplexedDatabase``: an
example is saved to all of them and replayed from any of them, so a worker's
failure is replayed first by every other worker reading one of those stores.

A store is described by its text, so that it crosses to a worker process or a
cluster node as a string and is opened there (a Redis client is not picklable).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Final
from urllib.parse import urlsplit

from yamabico.errors import YamabicoError

if TYPE_CHECKING:
    from hypothesis.database import ExampleDatabase
    from redis import Redis

REDIS_SCHEMES: Final = ("redis", "rediss", "unix")
#: Keys of the shared examples in Redis (Hypothesis's default prefix is not ours).
REDIS_KEY_PREFIX: Final = b"yamabico-fuzz:"
#: How long to wait for a Redis server before giving up on it [s].
REDIS_TIMEOUT_S: Final = 5.0


class ExamplesStoreError(YamabicoError):
    """A store of examples that cannot be used."""


def is_redis(spec: str) -> bool:
    """Whether ``spec`` names a Redis server rather than a folder."""
    return urlsplit(spec).scheme in REDIS_SCHEMES and "://" in spec


def check_store(spec: str) -> str:
    """Make ``spec`` usable before any work starts; the spec to hand the workers.

    A folder is created if missing; a Redis server must answer a ``PING``. The
    error names the option and the reason, in one line.
    """
    if is_redis(spec):
        client = _redis_client(spec)
        from redis.exceptions import RedisError

        try:
            client.ping()
        except (RedisError, OSError) as exc:
            raise ExamplesStoreError(
                f"--examples-db {spec}: no Redis server answers ({exc})"
            ) from None
        finally:
            client.close()
        return spec
    folder = Path(spec)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ExamplesStoreError(f"--examples-db {spec}: {exc.strerror}") from None
    return str(folder)


def open_store(specs: Sequence[str]) -> ExampleDatabase | None:
    """The Hypothesis database of ``specs`` (``None`` for none), on the worker that runs."""
    from hypothesis.database import DirectoryBasedExampleDatabase, MultiplexedDatabase

    stores: list[ExampleDatabase] = []
    for spec in specs:
        if is_redis(spec):
            from hypothesis.extra.redis import RedisExampleDatabase

            stores.append(RedisExampleDatabase(_redis_client(spec), key_prefix=REDIS_KEY_PREFIX))
        else:
            stores.append(DirectoryBasedExampleDatabase(spec))
    if not stores:
        return None
    return stores[0] if len(stores) == 1 else MultiplexedDatabase(*stores)


def _redis_client(spec: str) -> Redis:
    try:  # an optional extra (fleet): only a Redis store needs it
        import redis
    except ImportError:
        raise ExamplesStoreError(
            f"--examples-db {spec}: Redis needs the 'redis' package (pip install 'yamabico[fleet]')"
        ) from None
    try:
        return redis.Redis.from_url(
            spec, socket_timeout=REDIS_TIMEOUT_S, socket_connect_timeout=REDIS_TIMEOUT_S
        )
    except ValueError as exc:
        raise ExamplesStoreError(f"--examples-db {spec}: {exc}") from None
