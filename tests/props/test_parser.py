"""The property language's parser and its errors: file:line:column, what was expected,
"did you mean" for topics and fields."""

from __future__ import annotations

from pathlib import Path

import pytest

from yamabico.props import PropertyError, PropertySyntaxError, load, parse, properties
from yamabico.props import language as L


def test_hpl_shape_parses_with_metadata_and_comments() -> None:
    (p,) = parse(
        "# a comment\n# id: cd-late\n# description: the answer comes late\n"
        'after msg_send {key = 0}: msg_send as R {dst_name = "CD"}\n'
        "  causes msg_send {dst = @R.src} within 1.5 s\n",
        "x.props",
    )
    assert p.name == "cd-late" and p.description == "the answer comes late"
    assert p.scope.kind == L.AFTER and p.pattern.kind == L.RESPONSE
    assert p.pattern.within_us == 1_500_000 and p.pattern.first.alias == "R"
    assert p.where == "x.props:2:1"


def test_every_pattern_and_scope_word_parses() -> None:
    texts = [
        "globally: no fault",
        "until run_end: some fault within 10 ms",
        "after fault: at most 3 svc within 1 s",
        "after fault until run_end: state causes svc within 5 us",
        "globally: svc requires state",
        'globally: (fault or svc {status != "ok"}) forbids state within 2 ms',
        'globally: no state {to in {"wait", "active"} and not (pid in ![0 to 3]!)}',
        "globally: no svc {args.us * 2 + 1 >= 0x10 or -pid < -3}",
    ]
    for text in texts:
        assert len(properties(text)) == 1, text


@pytest.mark.parametrize(
    ("text", "where", "expected"),
    [
        ("globally: no msg_send {key = }", "1:30", "expected '(', '-'"),
        ("globaly: no fault", "1:1", "'globally'"),
        ("globally:\n  fault causes svc within", "2:26", "a number"),
        ("globally: at most x fault within 1 s", "1:19", "a whole number"),
        ("globally: no fault {pid = 3", "1:28", "'}'"),
    ],
)
def test_syntax_error_names_file_line_column_and_what_was_expected(
    text: str, where: str, expected: str
) -> None:
    with pytest.raises(PropertySyntaxError) as info:
        parse(text, "w.props")
    message = str(info.value)
    assert message.startswith(f"w.props:{where}: unexpected ")
    assert expected in message and "\n" not in message


def test_unknown_topic_suggests_the_nearest() -> None:
    with pytest.raises(
        PropertyError, match=r"1:14: unknown topic 'msg_sned'; did you mean 'msg_send'\?"
    ):
        properties("globally: no msg_sned")
    with pytest.raises(PropertyError, match=r"did you mean '/sim/pose'\?"):
        properties("globally: no /sim/poses")


def test_unknown_field_suggests_the_nearest() -> None:
    with pytest.raises(
        PropertyError, match=r"msg_send has no field 'dst_nam'; did you mean 'dst_name'\?"
    ):
        properties('globally: no msg_send {dst_nam = "CD"}')
    with pytest.raises(
        PropertyError, match=r"no message has a parameter 'bakc'; did you mean 'back'\?"
    ):
        properties("globally: no msg_send {args.bakc < 30}")
    with pytest.raises(
        PropertyError, match=r"/sim/pose has no field 'clearence'; did you mean 'clearance'"
    ):
        properties("globally: no /sim/pose {clearence < 0.05}")


def test_aliases_must_be_bound_before_use() -> None:
    with pytest.raises(PropertyError, match="alias @S is not bound"):
        properties("globally: fault as R causes svc {pid = @S.pid}")
    with pytest.raises(PropertyError, match="an alias names one event"):
        properties("globally: (fault as R or svc) causes svc {pid = @R.pid}")


def test_a_name_given_twice_is_refused(tmp_path: Path) -> None:
    f = tmp_path / "twice.props"
    f.write_text("# id: x\nglobally: no fault\n# id: x\nglobally: no svc\n")
    with pytest.raises(PropertyError, match=r"twice\.props:3:1: property .x. is already defined"):
        load(f)


def test_unreadable_file_is_one_line(tmp_path: Path) -> None:
    with pytest.raises(PropertyError, match="cannot read property file"):
        load(tmp_path / "missing.props")
