"""A newcomer's path, end to end: the Quick start's main job, then every tool on its log.

CI runs the README's two Quick start lines literally (install included); this test
runs the main job of line 1 in a temporary folder, as a user would after installing,
then audits, graphs, replays and reproduces what it recorded.
"""

from __future__ import annotations

import json
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import networkx as nx
import pytest

from yamabico.verify import IDS

README = Path(__file__).resolve().parents[2] / "README.md"


def quick_start_main_job() -> list[str]:
    """The command after the install in the Quick start's first line."""
    section = README.read_text(encoding="utf-8").split("## Quick start", 1)[1]
    first_line = section.split("```", 2)[1].splitlines()[1]
    job = first_line.split("&&", 1)[1].strip()
    assert job.startswith("yamabico ")
    return shlex.split(job)[1:]


def yamabico(*args: str, cwd: Path, check: int | None = 0) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "HOME": str(cwd / "home")}  # Rerun's first-run files stay here
    out = subprocess.run(
        [sys.executable, "-m", "yamabico", *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert "Traceback" not in out.stderr, out.stderr
    if check is not None:
        assert out.returncode == check, f"{args}: exit {out.returncode}\n{out.stdout}\n{out.stderr}"
    return out


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    cwd = tmp_path_factory.mktemp("newcomer")
    (cwd / "home").mkdir()
    out = yamabico(*quick_start_main_job(), cwd=cwd)
    match = re.search(r"(\S+\.mcap)", out.stdout)
    assert match, out.stdout
    log = cwd / match.group(1)
    assert log.is_file() and log.parent.name == "logs"
    return cwd, log


def test_the_main_job_records_the_default_maze_and_says_where(recorded: tuple[Path, Path]) -> None:
    _, log = recorded
    assert log.name == "maze-s0.mcap"


def test_verify_json_reports_every_invariant_holding(recorded: tuple[Path, Path]) -> None:
    cwd, log = recorded
    out = yamabico("verify", "--json", str(log), cwd=cwd)
    report = json.loads(out.stdout)
    assert report["ok"] is True
    (entry,) = report["logs"]
    assert entry["complete"] is True and entry["events"] > 1000
    assert len(entry["invariants"]) == len(IDS)
    assert all(inv["ok"] and not inv["violations"] for inv in entry["invariants"])


def test_graph_writes_graphml_that_networkx_reads_back(recorded: tuple[Path, Path]) -> None:
    cwd, log = recorded
    yamabico("graph", str(log), "-o", "g.graphml", cwd=cwd)
    g = nx.read_graphml(cwd / "g.graphml")
    names = {data.get("name") for _, data in g.nodes(data=True)}
    assert {"WALW", "FLW", "MF", "CD"} <= names
    assert g.number_of_edges() > 4


def test_replay_saves_an_rrd_that_rerun_accepts(recorded: tuple[Path, Path]) -> None:
    cwd, log = recorded
    yamabico("replay", str(log), "--save", "run.rrd", cwd=cwd)
    rrd = cwd / "run.rrd"
    assert rrd.stat().st_size > 10_000
    rerun = Path(sys.executable).with_name("rerun")
    env = {**os.environ, "HOME": str(cwd / "home")}
    subprocess.run(
        [str(rerun), "rrd", "verify", str(rrd)], check=True, env=env, capture_output=True
    )


def test_reproduce_re_runs_the_log_identically(recorded: tuple[Path, Path]) -> None:
    cwd, log = recorded
    out = yamabico("reproduce", str(log), cwd=cwd)
    assert "identical" in out.stdout.lower()


def readme_sample(command: str) -> list[str]:
    """The output lines the README shows for ``$ command`` (its console block)."""
    text = README.read_text(encoding="utf-8")
    block = text.split(f"$ {command}\n", 1)[1].split("```", 1)[0]
    return block.splitlines()


def in_order(sample: list[str], real: list[str]) -> bool:
    """Every line of ``sample`` but ``...`` is a line of ``real``, in the same order."""
    it = iter(real)
    return all(any(line == r for r in it) for line in sample if line != "...")


def test_the_readme_record_and_info_samples_are_the_real_output(
    recorded: tuple[Path, Path],
) -> None:
    cwd, log = recorded
    record = readme_sample("yamabico record")
    rerun = yamabico("record", cwd=cwd)  # the same run: replaces its own default log
    assert record == rerun.stdout.splitlines()
    info = yamabico("info", str(log.relative_to(cwd)), cwd=cwd).stdout.splitlines()
    sample = readme_sample("yamabico info logs/maze-s0.mcap")
    assert in_order(sample, info)
    facts = info[: info.index("events by kind")]
    assert sample[: len(facts)] == facts  # no row of the real output is left out
    column = facts[0].index("logs/")  # every value starts in the same column
    assert all(line[column - 1] == " " and line[column] != " " for line in facts), facts
    assert not in_order(["complete   yes (run_end: exit)"], info)  # the old misaligned row
