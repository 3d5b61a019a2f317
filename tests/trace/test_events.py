"""The trace contract, format 1: JSON encoding, validation, and the committed schema."""

from __future__ import annotations

import json
from pathlib import Path

import msgspec
import pytest
from hypothesis import given, settings

from tests.trace.strategies import any_event, ping_pong
from yamabico.trace import events as ev

SCHEMA_FILE = Path(__file__).resolve().parents[2] / "docs" / "trace-schema.json"
REGENERATE = (
    'python -c "import json; from yamabico.trace.events import json_schema; '
    'print(json.dumps(json_schema(), indent=2, sort_keys=True))" > docs/trace-schema.json'
)


@settings(max_examples=100, deadline=None)
@given(any_event)
def test_every_event_survives_encode_and_decode(event: ev.Event) -> None:
    assert ev.decode(ev.encode(event)) == event


def test_common_fields_and_kind_tag_are_written() -> None:
    event = ev.BufFree(seq=7, t=1200, pu="brain", buf=3)
    assert json.loads(ev.encode(event)) == {
        "kind": "buf_free",
        "seq": 7,
        "t": 1200,
        "pu": "brain",
        "buf": 3,
    }


def test_state_from_is_written_as_from() -> None:
    event = ev.State(seq=0, t=0, pu="brain", pid=1, from_=None, to="active", cause="boot")
    obj = json.loads(ev.encode(event))
    assert obj["from"] is None and "from_" not in obj
    assert ev.to_builtins(event)["from"] is None


def test_every_kind_of_issue_2_is_in_the_contract() -> None:
    assert list(ev.KINDS) == [
        "proc",
        "state",
        "svc",
        "buf_alloc",
        "buf_free",
        "msg_send",
        "msg_deliver",
        "msg_receive",
        "link_tx",
        "link_rx",
        "fault",
        "run_end",
    ]


@pytest.mark.parametrize(
    ("raw", "why"),
    [
        (b'{"kind":"buf_free","seq":1,"t":2,"pu":"a"}', "missing required field `buf`"),
        (b'{"kind":"buf_free","seq":1,"t":2.5,"pu":"a","buf":1}', "Expected `int`"),
        (b'{"kind":"teleport","seq":1,"t":2,"pu":"a"}', "Invalid value 'teleport'"),
        (b'{"seq":1,"t":2,"pu":"a","buf":1}', "missing required field `kind`"),
        (b'{"kind":"buf_free",', "truncated"),
        (b'{"kind":"buf_free" 1}', "malformed"),
    ],
)
def test_decode_rejects_a_malformed_event(raw: bytes, why: str) -> None:
    with pytest.raises(msgspec.DecodeError, match=why):
        ev.decode(raw)


def test_decode_accepts_extra_optional_fields() -> None:
    raw = b'{"kind":"buf_free","seq":1,"t":2,"pu":"a","buf":1,"note":"later version"}'
    assert ev.decode(raw) == ev.BufFree(seq=1, t=2, pu="a", buf=1)


def test_hand_built_run_is_numbered_from_zero() -> None:
    run = ping_pong(2)
    assert [e.seq for e in run] == list(range(len(run)))
    assert isinstance(run[-1], ev.RunEnd)


def test_committed_schema_is_the_generated_one() -> None:
    committed = json.loads(SCHEMA_FILE.read_text(encoding="utf-8"))
    assert committed == ev.json_schema(), f"docs/trace-schema.json is stale: {REGENERATE}"


def test_schema_names_every_kind_and_field() -> None:
    schema = ev.json_schema()
    defs = schema["$defs"]
    for kind, cls in ev.KINDS.items():
        definition = defs[cls.__name__]
        assert definition["properties"]["kind"] == {"enum": [kind]}
        written = set(definition["properties"])
        assert {"seq", "t", "pu", "kind"} <= written
    assert "from" in defs["State"]["properties"]
