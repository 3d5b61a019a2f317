"""The verifier's report and graph, from a second process or in-process: the same results."""

from __future__ import annotations

import sys
from pathlib import Path

import networkx as nx
import pytest

from tests.replay.helpers import small_machine
from tests.trace.strategies import ping_pong
from tests.trace.test_reader import bad_fourth_event_log
from yamabico.replay import audit
from yamabico.replay.audit import GRAPH, VERIFY, Background, graph_file, verify_file
from yamabico.trace.reader import open_log
from yamabico.trace.writer import McapWriter
from yamabico.verify import build_graph, verify


@pytest.fixture(scope="module")
def log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("audit") / "run.mcap"
    with McapWriter(path, scenario_name="small", seed=0) as writer:
        small_machine(writer).run(30_000)  # type: ignore[arg-type]
    return path


def test_the_second_process_finds_what_this_one_finds(
    log: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    want_report, want_graph = verify_file(str(log), 1000), graph_file(str(log))

    def here(*args: object) -> None:
        raise AssertionError("the work was done in this process")

    monkeypatch.setattr(audit, "run_job", here)  # the second process is not patched
    assert Background(VERIFY, log, window_ms=1000).result() == want_report
    graph = Background(GRAPH, log, window_ms=1000).result()
    assert nx.utils.graphs_equal(graph, want_graph)
    assert graph.number_of_nodes() == 4


def test_without_a_second_process_the_work_is_done_here(
    log: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(sys, "executable", "/nonexistent/python")
    background = Background(VERIFY, log, window_ms=1000)
    assert background.result() == verify_file(str(log), 1000)


def test_a_failing_second_process_falls_back_too(
    log: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(audit, "WORKER", "yamabico.no_such_module")
    assert Background(GRAPH, log, window_ms=1000).result().number_of_nodes() == 4


def test_an_unknown_job_is_refused(log: Path) -> None:
    with pytest.raises(ValueError, match="unknown audit job"):
        audit.run_job("fly", str(log), 1000)


def test_a_cut_log_is_audited_up_to_where_it_can_be_read(tmp_path: Path) -> None:
    whole = tmp_path / "run.mcap"
    with McapWriter(whole, scenario_name="small", seed=0, chunk_size=2000) as writer:
        small_machine(writer).run(30_000)  # type: ignore[arg-type]
    data = whole.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    readable = list(audit.until_failure(open_log(cut).events()))
    assert 0 < len(readable) < len(list(open_log(whole).events()))
    report, graph = audit.audit_file(str(cut), 1000)
    assert report.events == len(readable)
    assert not report.complete
    assert report == verify(readable, window_ms=1000)
    assert nx.utils.graphs_equal(graph, build_graph(readable))
    assert nx.utils.graphs_equal(graph_file(str(cut)), graph)


def test_a_log_with_a_malformed_event_is_audited_up_to_it(tmp_path: Path) -> None:
    path = bad_fourth_event_log(tmp_path / "bad.mcap")
    report, graph = audit.audit_file(str(path), 1000)
    assert report.events == 3
    assert report == verify(ping_pong(1)[:3], window_ms=1000)
    assert nx.utils.graphs_equal(graph, build_graph(ping_pong(1)[:3]))
