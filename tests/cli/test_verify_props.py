"""``yamabico verify --props``: properties beside the invariants in the table, the JSON
and the JUnit XML; a log's own [[properties]]; --only; bad property files."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from tests.cli.test_verify_cli import run
from yamabico.sim.builtins import text
from yamabico.sim.recording import record
from yamabico.sim.scenario import load_text

# The relay demo (docs/programs.md): PARENT sends each child <0>, <2 120>, <2 60> and <1>
# on a 500 ms cycle; the children tick <0 n> to it.
PASS = (
    "# id: ticks-answered\n"
    'globally: msg_send as S {src_name = "PARENT" and dst_name = "LOCAL" and key = 0}\n'
    '  causes msg_send {src_name = "LOCAL" and dst = @S.src} within 200 ms\n'
)
FAIL = '# id: never-stopped\nglobally: no msg_send {src_name = "PARENT" and key = 1}\n'
NEVER = "# id: no-sonar\nglobally: no /sim/sonar\n"
SCENARIO = (
    text("relay")
    + '\n[[properties]]\nname = "never-stopped"\n'
    + "text = 'globally: no msg_send {src_name = \"PARENT\" and key = 1}'\n"
)


@pytest.fixture(scope="module")
def relay(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 3 s relay run whose scenario carries one failing property."""
    path = tmp_path_factory.mktemp("relay") / "relay.mcap"
    record(load_text(SCENARIO, "relay.toml"), 0, path, duration_us=3_000_000)
    return path


def props_file(tmp_path: Path, text: str, name: str = "p.props") -> Path:
    f = tmp_path / name
    f.write_text(text)
    return f


def test_properties_join_the_table_and_decide_the_exit_code(
    tmp_path: Path, relay: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    ok = props_file(tmp_path, PASS + NEVER)
    code, out, _ = run(["verify", str(relay), "--no-log-props", "--props", str(ok)], capsys)
    assert code == 0 and "ticks-answered" in out and "vacuous: no-sonar" in out
    bad = props_file(tmp_path, FAIL, "bad.props")
    code, out, _ = run(["verify", str(relay), "--no-log-props", "--props", str(bad)], capsys)
    assert code == 1 and "FAIL" in out and "1 property(ies) failed: never-stopped" in out


def test_json_has_one_invariants_entry_per_property(
    tmp_path: Path, relay: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    f = props_file(tmp_path, PASS + FAIL + NEVER)
    code, out, _ = run(["verify", str(relay), "--props", str(f), "--json"], capsys)
    doc = json.loads(out)
    entries = {e["id"]: e for e in doc["logs"][0]["invariants"]}
    assert code == 1 and not doc["ok"]
    bad = entries["never-stopped"]
    assert bad["kind"] == "property" and bad["count"] >= 1 and not bad["ok"]
    first = bad["violations"][0]
    assert first["pu"] == "brain" and first["pid"] == 1 and first["property"] == "never-stopped"
    assert entries["no-sonar"]["vacuous"] is True and entries["ticks-answered"]["ok"]
    assert entries["log-complete"]["kind"] == "invariant"


def test_junit_has_a_test_case_per_property(
    tmp_path: Path, relay: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    f = props_file(tmp_path, PASS + FAIL)
    xml = tmp_path / "audit.xml"
    run(["verify", str(relay), "--no-log-props", "--props", str(f), "--junit", str(xml)], capsys)
    root = ET.parse(xml).getroot()
    case = {c.get("name"): c for c in root.iter("testcase")}
    assert case["never-stopped"].find("failure") is not None
    assert case["ticks-answered"].find("failure") is None and root.get("failures") == "1"


def test_only_selects_properties_and_invariants(
    tmp_path: Path, relay: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    f = props_file(tmp_path, PASS + NEVER)
    args = ["verify", str(relay), "--props", str(f), "--json", "--only", "no-sonar,seq-gap-free"]
    code, out, _ = run(args, capsys)
    ids = [e["id"] for e in json.loads(out)["logs"][0]["invariants"]]
    assert code == 0 and ids == ["seq-gap-free", "no-sonar"]
    code, _, err = run(["verify", str(relay), "--props", str(f), "--only", "no-sonr"], capsys)
    assert code == 2 and "did you mean 'no-sonar'?" in err


def test_a_logs_own_properties_are_checked_by_default(
    relay: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, out, _ = run(["verify", str(relay)], capsys)
    assert code == 1 and "never-stopped" in out
    code, out, _ = run(["verify", str(relay), "--no-log-props"], capsys)
    assert code == 0 and "never-stopped" not in out


@pytest.mark.parametrize(
    ("body", "message"),
    [
        ("globally:\n  no fault {pid = }\n", "bad.props:2:19: unexpected '}'; expected "),
        ("globally: no faults\n", "bad.props:1:14: unknown topic 'faults'; did you mean 'fault'?"),
        ("globally: no fault {pdi = 1}\n", "fault has no field 'pdi'; did you mean 'pid'?"),
    ],
)
def test_bad_property_files_exit_2_with_one_line(
    tmp_path: Path, relay: Path, capsys: pytest.CaptureFixture[str], body: str, message: str
) -> None:
    f = props_file(tmp_path, body, "bad.props")
    code, out, err = run(["verify", str(relay), "--props", str(f)], capsys)
    assert code == 2 and out == ""
    assert err.startswith("error: ") and message in err and err.count("\n") == 1
