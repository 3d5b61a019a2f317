"""An exploration stopped midway and resumed from its saved progress finds what one
uninterrupted exploration finds; a save that is not this exploration's is refused."""

from __future__ import annotations

from pathlib import Path

import msgspec
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.explore.races import answer_before_alarm, two_senders
from tests.explore.test_soundness import _plans, _tied_target
from yamabico.errors import YamabicoError
from yamabico.explore import Limits, dfs, sample
from yamabico.explore.checkpoint import Checkpointer, Key, decode, encode
from yamabico.explore.run import Run, Target
from yamabico.explore.search import OnProgress, Progress, Stats
from yamabico.explore.units import Node
from yamabico.fleet import SerialEngine

KEY = Key("0123456789abcdef", "dfs seed 0", "a" * 40)


class Stop(Exception):
    """Stands for a Ctrl-C after a given round."""


def _stopped_after(rounds: int) -> tuple[list[bytes], OnProgress]:
    """An ``on_progress`` that saves each round and stops the exploration after ``rounds``."""
    saved: list[bytes] = []

    def on_progress(progress: Progress) -> None:
        saved.append(encode(KEY, progress))
        if len(saved) >= rounds:
            raise Stop

    return saved, on_progress


def _resumed_dfs(target: Target, limits: Limits, rounds: int, budget: int) -> Stats:
    """``dfs`` stopped after ``rounds`` rounds, then resumed from the last save."""
    saved, on_progress = _stopped_after(rounds)
    try:
        return dfs(target, limits, budget=budget, engine=SerialEngine(), on_progress=on_progress)
    except Stop:
        start = decode(saved[-1], Path("x.checkpoint"), KEY)
    return dfs(target, limits, budget=budget, engine=SerialEngine(), start=start)


def _resumed_sample(target: Target, limits: Limits, strategy: str, rounds: int) -> Stats:
    saved, on_progress = _stopped_after(rounds)
    try:
        return sample(target, limits, seed=3, strategy=strategy, on_progress=on_progress)
    except Stop:
        start = decode(saved[-1], Path("x.checkpoint"), KEY)
    return sample(target, limits, seed=3, strategy=strategy, start=start)


# Always a run limit: an unbounded dfs of a machine full of ties can take 100,000 runs.
_limits = st.builds(
    Limits,
    max_deviations=st.none() | st.integers(0, 3),
    max_runs=st.integers(1, 80),
    keep_going=st.booleans(),
)


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_plans(), st.sampled_from([300, 301]), _limits, st.integers(1, 6), st.integers(1, 5))
def test_a_dfs_resumed_after_any_round_finds_what_one_pass_finds(
    plan: list[list[tuple[int, int]]], hi: int, limits: Limits, budget: int, rounds: int
) -> None:
    target = _tied_target(plan, hi)
    one = dfs(target, limits)
    assert _resumed_dfs(target, limits, rounds, budget).found() == one.found()


@pytest.mark.parametrize("target", [two_senders(700), answer_before_alarm()])
@pytest.mark.parametrize("keep_going", [False, True])
def test_a_resumed_dfs_finds_the_same_failures_in_the_same_order(
    target: Target, keep_going: bool
) -> None:
    limits = Limits(max_deviations=None if keep_going else 2, keep_going=keep_going)
    one = dfs(target, limits)
    assert one.failures  # the planted race
    for rounds in (1, 2, 4):
        again = _resumed_dfs(target, limits, rounds, budget=2)
        assert again.found() == one.found()
        assert again.failures == one.failures


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    _plans(), st.sampled_from(["random", "pct"]), st.integers(1, 130), st.integers(1, 3),
    st.booleans(),
)  # fmt: skip
def test_sampled_runs_resumed_after_any_unit_are_the_same_runs(
    plan: list[list[tuple[int, int]]], strategy: str, runs: int, rounds: int, keep_going: bool
) -> None:
    target = _tied_target(plan, 301)
    limits = Limits(max_deviations=2, max_runs=runs, keep_going=keep_going)
    one = sample(target, limits, seed=3, strategy=strategy)
    assert _resumed_sample(target, limits, strategy, rounds).found() == one.found()


def test_a_resumed_sample_finds_the_race_where_one_pass_does() -> None:
    target = two_senders(700)
    limits = Limits(max_deviations=2, max_runs=200)
    one = sample(target, limits, seed=3, strategy="random")
    assert one.failures
    assert _resumed_sample(target, limits, "random", 1).found() == one.found()


def test_progress_survives_the_file_whole() -> None:
    run = dfs(two_senders(700), Limits(max_deviations=1, max_runs=3, keep_going=True))
    assert run.failures
    node = Node([0, 2, 1], {"b": frozenset({"pu:b", "world"}), "a": frozenset()})
    progress = Progress([run.failures[:1], node, run.failures[:1]], 7, 1.5)
    back = decode(encode(KEY, progress), Path("x"), KEY)
    assert back.slots == progress.slots
    assert (back.units, back.elapsed_s, back.runs) == (7, 1.5, 2)
    # The same progress gives the same bytes (sleep sets are sorted).
    twin = Node([0, 2, 1], {"a": frozenset(), "b": frozenset({"world", "pu:b"})})
    again = Progress([run.failures[:1], twin, run.failures[:1]], 7, 1.5)
    assert encode(KEY, again) == encode(KEY, progress)


def test_a_save_that_is_not_this_explorations_is_refused() -> None:
    progress = Progress([Node([], {})], 1, 0.1)
    data = encode(KEY, progress)
    assert decode(data, Path("x"), KEY).slots == [Node([], {})]
    with pytest.raises(YamabicoError, match="other code"):
        decode(data, Path("x"), Key(KEY.config_hash, KEY.unit, "b" * 40))
    with pytest.raises(YamabicoError, match="another exploration"):
        decode(data, Path("x"), Key(KEY.config_hash, "dfs seed 1", KEY.commit))
    with pytest.raises(YamabicoError, match="another exploration"):
        decode(data, Path("x"), Key("fedcba9876543210", KEY.unit, KEY.commit))
    with pytest.raises(YamabicoError, match="is not an exploration checkpoint"):
        decode(b"not msgpack at all", Path("x"), KEY)
    with pytest.raises(YamabicoError, match="is not an exploration checkpoint"):
        decode(data[:-3], Path("x"), KEY)  # cut short
    other = msgspec.msgpack.decode(data)
    other["kind"] = "a ledger"
    with pytest.raises(YamabicoError, match="not a format-1 exploration checkpoint"):
        decode(msgspec.msgpack.encode(other), Path("x"), KEY)


def test_a_run_whose_labels_are_not_in_the_table_is_corrupt() -> None:
    run = _first_run(two_senders(700))
    assert run.labels  # it met choice points
    good = encode(KEY, Progress([[run]], 1, 0.0))
    assert decode(good, Path("x"), KEY).slots == [[run]]
    data = msgspec.msgpack.decode(good)
    data["labels"] = []  # the run points into an empty table
    with pytest.raises(YamabicoError, match="corrupt"):
        decode(msgspec.msgpack.encode(data), Path("x"), KEY)


def _first_run(target: Target) -> Run:
    """The first run of a dfs, as saved after its first round."""
    saved, on_progress = _stopped_after(1)
    with pytest.raises(Stop):
        dfs(target, Limits(max_deviations=1), budget=1, engine=SerialEngine(),
            on_progress=on_progress)  # fmt: skip
    slots = decode(saved[0], Path("x"), KEY).slots
    return next(s for s in slots if not isinstance(s, Node))[0]


def test_the_checkpointer_writes_when_due_beside_its_target(tmp_path: Path) -> None:
    path = tmp_path / "out" / KEY.file_name()
    lazy = Checkpointer(path, KEY, every_s=3600.0)
    lazy.offer(Progress([Node([], {})], 1, 0.0))
    assert not path.exists()  # not due
    assert lazy.save() == 0  # Ctrl-C: saved at once (no run yet), its folder made
    assert lazy.load().slots == [Node([], {})]
    eager = Checkpointer(path, KEY, every_s=1e-9)
    assert eager.save() is None  # nothing to save yet
    eager.offer(Progress([Node([1], {})], 2, 0.0))
    assert eager.saves == 1
    assert eager.load().slots == [Node([1], {})]
    assert sorted(p.name for p in path.parent.iterdir()) == [path.name]  # no part file left
    eager.discard()
    assert not path.exists()
    eager.discard()  # already gone: nothing to do
