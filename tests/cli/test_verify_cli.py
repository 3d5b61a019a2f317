"""``yamabico verify`` and ``yamabico graph``: tables, JSON, JUnit, exit codes, bad input."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path

import msgspec
import networkx as nx
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.writer import CompressionType, Writer

from tests.verify.builder import baseline, find, replace, rounds
from yamabico.cli import main
from yamabico.trace.events import Event, json_schema
from yamabico.trace.writer import McapWriter
from yamabico.verify import IDS


def write(path: Path, events: Sequence[Event], *, chunk_size: int | None = None) -> Path:
    """Record ``events`` to an MCAP log."""
    writer = (
        McapWriter(path, scenario_name="test", seed=0)
        if chunk_size is None
        else McapWriter(path, scenario_name="test", seed=0, chunk_size=chunk_size)
    )
    for e in events:
        writer.emit(e)
    writer.close()
    return path


def write_raw(path: Path, payloads: Sequence[bytes]) -> Path:
    """An MCAP log whose ``/rcs/events`` messages are the given JSON bytes, unchecked."""
    with path.open("wb") as f:
        w = Writer(f, compression=CompressionType.ZSTD)
        w.start()
        w.add_metadata("yamabico.run", {"format_version": "1", "scenario": "raw", "seed": "0"})
        schema = w.register_schema(
            name="yamabico.trace.Event", encoding="jsonschema",
            data=json.dumps(json_schema()).encode(),
        )  # fmt: skip
        channel = w.register_channel(topic="/rcs/events", message_encoding="json", schema_id=schema)
        for i, p in enumerate(payloads):
            w.add_message(channel_id=channel, log_time=i, publish_time=i, data=p, sequence=i)
        w.finish()  # type: ignore[no-untyped-call]
    return path


def run(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    """Run the command line; (exit code, stdout, stderr)."""
    with pytest.raises(SystemExit) as exit_info:
        main(args)
    out, err = capsys.readouterr()
    code = exit_info.value.code
    return (code if isinstance(code, int) else 0), out, err


@pytest.fixture(scope="module")
def good(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write(tmp_path_factory.mktemp("logs") / "good.mcap", baseline())


@pytest.fixture(scope="module")
def bad(tmp_path_factory: pytest.TempPathFactory) -> Path:
    events = baseline()
    i = find(events, "msg_send", msg=2)
    return write(tmp_path_factory.mktemp("logs") / "bad.mcap", replace(events, i, len=3))


# -- verify ----------------------------------------------------------------------------------


def test_verify_a_good_log_prints_a_table_and_exits_0(
    good: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, out, err = run(["verify", str(good)], capsys)
    assert code == 0, err
    for invariant in IDS:
        assert invariant in out
    assert "all invariants hold" in out
    assert "occupancy A:" in out


def test_verify_a_bad_log_exits_1_and_names_the_counterexample(
    bad: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, out, _ = run(["verify", str(bad)], capsys)
    assert code == 1
    assert "FAIL" in out and "message-length" in out
    seq = find(baseline(), "msg_send", msg=2)
    assert f"seq {seq}," in out


def test_verify_json_is_one_object_of_the_pinned_shape(
    good: Path, bad: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, out, _ = run(["verify", str(good), str(bad), "--json"], capsys)
    assert code == 1
    obj = json.loads(out)  # exactly one JSON document on stdout
    assert obj["ok"] is False
    assert [log["path"] for log in obj["logs"]] == [str(good), str(bad)]
    first, second = obj["logs"]
    assert first["ok"] is True and first["complete"] is True
    assert first["events"] == len(baseline())
    assert [r["id"] for r in first["invariants"]] == list(IDS)
    for r in first["invariants"]:
        assert set(r) >= {"id", "ok", "violations"}
    failed = [r for r in second["invariants"] if not r["ok"]]
    assert [r["id"] for r in failed] == ["message-length"]
    (v,) = failed[0]["violations"]
    assert set(v) == {"seq", "t", "pu", "pid", "message"}
    assert v["seq"] == find(baseline(), "msg_send", msg=2)
    assert v["pu"] == "A" and v["pid"] == 1 and isinstance(v["t"], int)


def test_verify_only_reports_the_chosen_invariants(
    bad: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, out, _ = run(
        ["verify", str(bad), "--json", "--only", "pid-range,hierarchy-acyclic"], capsys
    )
    assert code == 0  # the failing invariant was not selected
    ids = [r["id"] for r in json.loads(out)["logs"][0]["invariants"]]
    assert ids == ["pid-range", "hierarchy-acyclic"]


def test_verify_an_unknown_invariant_id_exits_2_with_a_suggestion(
    good: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, out, err = run(["verify", str(good), "--only", "priority-dispach"], capsys)
    assert code == 2 and out == ""
    assert err.startswith("error: unknown invariant id 'priority-dispach'")
    assert "did you mean 'priority-dispatch'?" in err


def test_verify_writes_junit(
    good: Path, bad: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    report = tmp_path / "audit.xml"
    code, _, _ = run(["verify", str(good), str(bad), "--junit", str(report)], capsys)
    assert code == 1
    root = ET.parse(report).getroot()
    assert root.tag == "testsuites"
    suites = root.findall("testsuite")
    assert [s.get("name") for s in suites] == [str(good), str(bad)]
    assert [len(s.findall("testcase")) for s in suites] == [len(IDS), len(IDS)]
    failures = [
        c.get("name") for c in suites[1].findall("testcase") if c.find("failure") is not None
    ]
    assert failures == ["message-length"]
    assert root.get("failures") == "1"


def test_verify_window_ms_changes_the_occupancy_window(
    good: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, out, _ = run(["verify", str(good), "--json", "--window-ms", "2"], capsys)
    assert code == 0
    occ = json.loads(out)["logs"][0]["invariants"][list(IDS).index("occupancy-under-100")]
    assert occ["details"]["window_us"] == 2000


def test_verify_rejects_a_zero_window(good: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run(["verify", str(good), "--window-ms", "0"], capsys)
    assert code == 2 and err.startswith("error:")


def test_verify_a_truncated_log_fails_log_complete(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    events = rounds(100)  # many chunks: cut in the middle, the first ones survive
    path = write(tmp_path / "run.mcap", events, chunk_size=512)
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(path.read_bytes()[: path.stat().st_size * 2 // 3])
    code, out, err = run(["verify", str(cut), "--json"], capsys)
    assert code == 1, err
    log = json.loads(out)["logs"][0]
    assert log["complete"] is False and 0 < log["events"] < len(events)
    failed = [r["id"] for r in log["invariants"] if not r["ok"]]
    assert failed == ["log-complete"]


def test_verify_random_bytes_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "noise.mcap"
    path.write_bytes(bytes(range(256)) * 10)
    code, out, err = run(["verify", str(path)], capsys)
    assert code == 2 and "unreadable" in out  # an entry of the report, not an abort
    assert err.startswith("error:") and err.count("\n") == 1 and "Traceback" not in err


def test_verify_a_missing_file_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run(["verify", str(tmp_path / "nope.mcap")], capsys)
    assert code == 2 and "no such file" in err


def test_verify_a_message_with_a_missing_field_is_a_clear_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    good = [msgspec.json.encode(e) for e in baseline()]
    broken = json.loads(good[10])
    del broken["pid"]
    payloads = [*good[:10], json.dumps(broken).encode(), *good[11:]]
    code, _, err = run(["verify", str(write_raw(tmp_path / "x.mcap", payloads))], capsys)
    assert code == 2
    assert err.startswith("error:") and "pid" in err and "Traceback" not in err


@pytest.mark.parametrize(
    ("change", "codes"),
    [
        ({"data": "00" * 600_000}, (1, 2)),  # a huge field
        ({"seq": 10**30}, (1, 2)),  # a huge number
        ({"pid": -(2**40)}, (1, 2)),
        ({"name": "x" * 100_000}, (0,)),  # long, but no rule limits a name
    ],
    ids=["huge-data", "huge-seq", "huge-negative-pid", "long-name"],
)
def test_verify_huge_fields_are_an_error_or_a_failed_invariant(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    change: dict[str, object],
    codes: tuple[int, ...],
) -> None:
    events = baseline()
    i = find(events, "msg_send", msg=2) if "data" in change else 0
    obj = json.loads(msgspec.json.encode(events[i]))
    obj.update(change)
    payloads = [msgspec.json.encode(e) for e in events]
    payloads[i] = json.dumps(obj).encode()
    code, out, err = run(
        ["verify", "--json", str(write_raw(tmp_path / "x.mcap", payloads))], capsys
    )
    assert code in codes, (out[:300], err)
    assert "Traceback" not in err
    if code == 2:
        assert err.startswith("error:")
        assert "error" in json.loads(out)["logs"][0]
    else:
        assert json.loads(out)["ok"] is (code == 0)


@settings(max_examples=25, deadline=None, suppress_health_check=list(HealthCheck))
@given(st.binary(max_size=2000))
def test_verify_never_tracebacks_on_random_bytes(
    tmp_path_factory: pytest.TempPathFactory, data: bytes
) -> None:
    path = tmp_path_factory.mktemp("fuzz") / "x.mcap"
    path.write_bytes(data)
    with pytest.raises(SystemExit) as exit_info:
        main(["verify", str(path)])
    assert exit_info.value.code == 2


@settings(max_examples=25, deadline=None, suppress_health_check=list(HealthCheck))
@given(st.integers(0, 10**9), st.integers(0, 255))
def test_verify_never_tracebacks_on_a_corrupted_log(
    good: Path, tmp_path_factory: pytest.TempPathFactory, where: int, byte: int
) -> None:
    data = bytearray(good.read_bytes())
    data[where % len(data)] = byte
    path = tmp_path_factory.mktemp("flip") / "x.mcap"
    path.write_bytes(bytes(data))
    with pytest.raises(SystemExit) as exit_info:
        main(["verify", "--json", str(path)])
    assert exit_info.value.code in (0, 1, 2)


# -- graph -----------------------------------------------------------------------------------


def test_graph_writes_graphml(
    good: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out_path = tmp_path / "g.graphml"
    code, out, err = run(["graph", str(good), "-o", str(out_path)], capsys)
    assert code == 0, err
    assert out.startswith(f"{out_path}: 4 nodes, ")
    g = nx.read_graphml(out_path, force_multigraph=True)
    assert {"A/1", "A/2", "B/1", "A/0"} <= set(g.nodes)
    assert g.nodes["A/1"]["name"] == "P" and g.nodes["A/1"]["priority"] == 10
    kinds = sorted(d["kind"] for _, _, d in g.edges(data=True))
    assert kinds.count("child") == 2


def test_graph_writes_node_link_json(
    good: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out_path = tmp_path / "g.json"
    code, _, err = run(["graph", str(good), "-o", str(out_path)], capsys)
    assert code == 0, err
    g = nx.node_link_graph(json.loads(out_path.read_text()), edges="edges")
    e = g.get_edge_data("A/1", "B/1")
    assert e["key=2"]["count"] == 1 and e["key=2"]["bytes"] == 3
    assert e["key=2"]["latency_min_us"] == e["key=2"]["latency_max_us"] == 920
    assert e["child"]["kind"] == "child"


def test_graph_writes_dot(good: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out_path = tmp_path / "g.dot"
    code, _, err = run(["graph", str(good), "-o", str(out_path)], capsys)
    assert code == 0, err
    text = out_path.read_text()
    assert text.startswith("digraph yamabico {") and text.rstrip().endswith("}")
    assert '"A/1" -> "B/1"' in text and 'label="child"' in text


def test_graph_rejects_an_unknown_suffix(
    good: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, _, err = run(["graph", str(good), "-o", str(tmp_path / "g.png")], capsys)
    assert code == 2 and err.startswith("error:") and ".graphml" in err
    assert not (tmp_path / "g.png").exists()


def test_graph_of_an_unreadable_log_exits_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "noise.mcap"
    path.write_bytes(b"not a log")
    code, _, err = run(["graph", str(path), "-o", str(tmp_path / "g.json")], capsys)
    assert code == 2 and err.startswith("error:")
