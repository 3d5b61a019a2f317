"""The Python API: verify() on any iterable, reports, JSON, JUnit, --only, the graph."""

from __future__ import annotations

import json
import subprocess
import sys
import xml.etree.ElementTree as ET
from typing import Any

import networkx as nx
import pytest

from tests.verify.builder import baseline, find, replace
from yamabico.verify import (
    IDS,
    Checker,
    UnknownInvariantError,
    build_graph,
    to_json_obj,
    to_junit,
    verify,
)
from yamabico.verify.report import MAX_STORED


def test_the_verifier_never_imports_the_kernel_or_the_simulator() -> None:
    code = (
        "import sys, yamabico.verify; "
        "bad = [m for m in sys.modules if m.split('.')[:2] in "
        "(['yamabico', 'kernel'], ['yamabico', 'sim'], ['yamabico', 'programs'])]; "
        "print(bad)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_verify_takes_any_iterable_once() -> None:
    events = baseline()
    assert verify(iter(events)).ok
    assert verify(e for e in events).events == len(events)


def test_only_keeps_the_chosen_invariants_in_id_order() -> None:
    report = verify(baseline(), only=["hierarchy-acyclic", "log-complete"])
    assert [r.id for r in report.invariants] == ["log-complete", "hierarchy-acyclic"]


def test_only_rejects_an_unknown_id_with_the_closest_one() -> None:
    with pytest.raises(UnknownInvariantError, match="did you mean 'buffers-freed'"):
        verify(baseline(), only=["buffer-freed"])


def test_violations_are_capped_but_counted() -> None:
    events = baseline()
    i = find(events, "svc", svc="compute")
    # The log stops with 150 SVCs of an undeclared pid: 150 pid-range violations.
    bad = [replace(events, i, pid=9, seq=i + k)[i] for k in range(MAX_STORED + 50)]
    report = verify([*events[:i], *bad])
    r = report.result("pid-range")
    assert r.count == MAX_STORED + 50 and len(r.violations) == MAX_STORED
    assert [v.seq for v in r.violations] == list(range(i, i + MAX_STORED))
    assert report.failed == ["log-complete", "pid-range"]


def test_json_object_shape() -> None:
    events = baseline()
    report = verify(replace(events, find(events, "msg_send", msg=2), key=9))
    obj = json.loads(json.dumps(to_json_obj([report])))
    assert obj["ok"] is False
    (log,) = obj["logs"]
    assert set(log) == {"path", "ok", "complete", "problem", "notes", "events", "invariants"}
    assert [r["id"] for r in log["invariants"]] == list(IDS)
    ml = log["invariants"][IDS.index("message-length")]
    assert ml["ok"] is False and ml["count"] == 1
    assert ml["violations"][0] == {
        "seq": find(events, "msg_send", msg=2),
        "t": 1360,
        "pu": "A",
        "pid": 1,
        "message": "message 2 has key 9, but its first byte is 0",
    }


def test_junit_has_a_test_case_per_invariant_and_a_failure_per_failed_one() -> None:
    events = baseline()
    bad = verify(replace(events, find(events, "msg_send", msg=2), key=9))
    good = verify(events)
    root = ET.fromstring(to_junit([good, bad]))
    assert root.get("tests") == str(2 * len(IDS)) and root.get("failures") == "1"
    failure = root.find("./testsuite[2]/testcase[@name='message-length']/failure")
    assert failure is not None and "key 9" in (failure.get("message") or "")


def test_a_checker_finishes_once() -> None:
    c = Checker()
    c.feed(baseline())
    c.report()
    with pytest.raises(RuntimeError):
        c.report()


def test_build_graph_aggregates_messages_and_declared_children() -> None:
    g = build_graph(baseline())
    assert isinstance(g, nx.MultiDiGraph)
    assert g.nodes["A/1"]["name"] == "P" and g.nodes["A/0"]["kind"] == "rcs"
    assert g.nodes["A/1"]["running_us"] == 680
    jobs = g.get_edge_data("A/0", "A/1")
    assert jobs["key=0"]["count"] == 1 and jobs["key=7"]["count"] == 1
    local = g.get_edge_data("A/1", "A/2")
    assert local["key=0"]["latency_median_us"] == 0.0  # C preempts P and receives at once
    assert local["child"] == {"kind": "child"}
    answer = g.get_edge_data("A/2", "A/1")["key=1"]
    assert answer["latency_min_us"] == answer["latency_max_us"] == 1710 - 1460
    assert sorted((u, v) for u, v, k in g.edges(keys=True) if k == "child") == [
        ("A/1", "A/2"),
        ("A/1", "B/1"),
    ]


def test_verify_log_reports_progress_up_to_the_last_event(
    tmp_path: pytest.TempPathFactory, monkeypatch: pytest.MonkeyPatch
) -> None:
    from pathlib import Path

    from yamabico.trace.writer import McapWriter
    from yamabico.verify import api

    monkeypatch.setattr(api, "PROGRESS_EVERY", 10)
    events = baseline()
    path = Path(str(tmp_path)) / "base.mcap"
    with McapWriter(path, scenario_name="base", scenario_text="", seed=0) as writer:
        for event in events:
            writer.emit(event)
    seen: list[int] = []
    report = api.verify_log(path, on_progress=seen.append)
    assert report.ok
    assert seen == [*range(10, len(events) + 1, 10), len(events)]


def test_verify_batches_reports_as_verify_on_the_same_events() -> None:
    from yamabico.kernel import Compute, Context, Machine, Send, Wait
    from yamabico.trace.sink import ListSink
    from yamabico.verify.api import verify_batches

    def ping(ctx: Context) -> Any:
        yield Send(2, b"\x00")
        while True:
            msg = yield Wait()
            yield Compute(50)
            yield Send(msg.sender, b"\x00")

    def pong(ctx: Context) -> Any:
        while True:
            msg = yield Wait()
            yield Send(msg.sender, b"\x01")

    sink = ListSink()
    m = Machine(sink=sink)
    m.add_pu("a", pool_bytes=64)
    m.add_process("a", 1, "ping", ping, priority=2)
    m.add_process("a", 2, "pong", pong, priority=1)
    m.run(20_000)
    batches = list(sink.batches())
    report = verify_batches(batches)
    assert report.complete and report.events == m.events_emitted
    assert report == verify(sink.events)
    # A batch without its run_end: incomplete, as with the events.
    cut = verify_batches(batches[:-1] if len(batches) > 1 else [(0, batches[0][1][:-5])])
    assert not cut.complete
