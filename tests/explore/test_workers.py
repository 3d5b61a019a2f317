"""Exploration on several workers finds exactly what one worker finds, in the same order.

The ``dfs`` tree is cut into units (``yamabico.explore.units``); whatever the cut
(any budget of runs per unit) and whatever the engine, the runs are counted in the
preorder one worker takes: the same runs, schedules, final states, choice points,
the same failures in the same order and the same completeness.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.cli.test_explore_cli import planted_parent, run_main
from tests.explore.test_soundness import _plans, _tied_target
from yamabico.explore import Limits, dfs, sample
from yamabico.explore.scenario import scenario_target
from yamabico.fleet import ProcessEngine, SerialEngine
from yamabico.sim import build as wiring
from yamabico.sim.builtins import load
from yamabico.sim.scenario import load_text

_limits = st.builds(
    Limits,
    max_deviations=st.integers(0, 3),
    max_runs=st.none() | st.integers(1, 40),
    keep_going=st.booleans(),
)


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_plans(), st.sampled_from([300, 301]), _limits, st.integers(1, 9), st.booleans())
def test_any_cut_of_the_tree_counts_the_runs_one_worker_counts(
    plan: list[list[tuple[int, int]]], hi: int, limits: Limits, budget: int, reduce: bool
) -> None:
    target = _tied_target(plan, hi)
    one = dfs(target, limits, reduce=reduce)
    cut = dfs(target, limits, reduce=reduce, budget=budget, engine=SerialEngine())
    assert cut.found() == one.found()
    assert one.units == 1


def _slow_line(monkeypatch: pytest.MonkeyPatch) -> str:
    """The relay whose parent assumes the remote tick comes early, on a slow line."""
    _pu, pid, _program, children, servers = wiring.RELAY["PARENT"]
    monkeypatch.setitem(wiring.RELAY, "PARENT", ("brain", pid, planted_parent, children, servers))
    text = load("relay").text.replace("duration_s = 10", "duration_s = 1")
    return text + "\n[links.brain-io]\nper_msg_us = [500, 80000]\n"


@pytest.mark.parametrize("keep_going", [False, True])
def test_two_worker_processes_find_what_one_finds(
    monkeypatch: pytest.MonkeyPatch, keep_going: bool
) -> None:
    target = scenario_target(load_text(_slow_line(monkeypatch), "slow-line.toml"), 0)
    limits = Limits(max_deviations=2, keep_going=keep_going)
    one = dfs(target, limits)
    with ProcessEngine(2) as engine:
        two = dfs(target, limits, engine=engine)
    assert two.units > 1  # it was cut
    assert two.found() == one.found()
    assert one.failures  # the planted race, first in the same place
    assert two.failures[0] == one.failures[0]


@pytest.mark.parametrize("strategy", ["random", "pct"])
def test_sampled_runs_do_not_depend_on_the_workers(
    monkeypatch: pytest.MonkeyPatch, strategy: str
) -> None:
    target = scenario_target(load_text(_slow_line(monkeypatch), "slow-line.toml"), 0)
    limits = Limits(max_deviations=2, max_runs=24, keep_going=True)
    one = sample(target, limits, seed=5, strategy=strategy)
    with ProcessEngine(2) as engine:
        two = sample(target, limits, seed=5, strategy=strategy, engine=engine)
    assert two.units > 1
    assert two.found() == one.found()
    assert one.runs == 24


def _without_clock(out: str) -> dict[str, object]:
    s = json.loads(out)
    for key in ("elapsed_s", "transitions_per_s"):
        s.pop(key)
    return s  # type: ignore[no-any-return]


def test_the_command_prints_the_same_with_one_and_two_workers(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "slow-line.toml"
    path.write_text(_slow_line(monkeypatch), encoding="utf-8")
    got = []
    for workers in ("1", "2"):
        out_dir = tmp_path / f"w{workers}"
        args = ["explore", str(path), "--out", str(out_dir), "--json", "--workers", workers]
        code, out, _ = run_main(args, capsys)
        assert code == 1, out
        summary = _without_clock(out)
        ce = summary.pop("counterexample")
        assert isinstance(ce, dict)
        ce["log"] = Path(ce["log"]).name  # the same file, in each run's own --out
        ce["scenario"] = Path(ce["scenario"]).name
        summary["ledger"] = Path(str(summary["ledger"])).name  # each run's own --out, too
        got.append((summary, ce))
    assert got[0] == got[1]


def test_workers_must_be_positive(capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run_main(["explore", "relay", "--workers", "0"], capsys)
    assert code == 2 and "--workers" in err
