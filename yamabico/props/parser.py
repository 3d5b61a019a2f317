"""Parse property text (a ``.props`` file, or one property) into the syntax tree.

The grammar is ``grammar.lark`` beside this module (lark, LALR with the
contextual lexer, so field names such as ``to`` and ``from`` stay field names).
A syntax error becomes one :class:`PropertySyntaxError` line:
``file:line:column: unexpected 'x'; expected one of: ...`` with the expected
tokens in words, not lark's terminal names.
"""

from __future__ import annotations

import functools
from importlib import resources
from typing import Any

import lark
from lark import Token, Transformer, v_args

from yamabico.errors import YamabicoError
from yamabico.props import language as L


class PropertyError(YamabicoError):
    """A property file or text that cannot be used (syntax, unknown topic or field)."""


class PropertySyntaxError(PropertyError):
    """The text is not in the property language."""


#: What each terminal means, for "expected ..." in error messages.
_WORDS: dict[str, str] = {
    "TOPIC": "a topic (msg_send, /sim/pose, ...)",
    "NAME": "a name",
    "ID": "a property name",
    "VAR": "an alias reference (@R)",
    "HEX": "a number",
    "INT": "a whole number",
    "NUMBER": "a number",
    "UNIT": "a time unit (s, ms, us)",
    "CMP": "a comparison (=, !=, <, <=, >, >=)",
    "ADD": "'+' or '-'",
    "MUL": "'*' or '/'",
    "RANGE_OPEN": "'[' or '!['",
    "RANGE_CLOSE": "']' or ']!'",
    "STRING": 'a string ("...")',
    "META_ID": "'# id:'",
    "META_TITLE": "'# title:'",
    "META_DESC": "'# description:'",
    "$END": "the end of the text",
}


@functools.cache
def _parser() -> lark.Lark:
    text = resources.files("yamabico.props").joinpath("grammar.lark").read_text("utf-8")
    return lark.Lark(text, parser="lalr", lexer="contextual", propagate_positions=True)


def _expected(names: set[str] | frozenset[str], parser: lark.Lark) -> str:
    words: set[str] = set()
    patterns = {t.name: t.pattern for t in parser.terminals}
    for name in names:
        if name in _WORDS:
            words.add(_WORDS[name])
        elif name in patterns and isinstance(patterns[name], lark.lexer.PatternStr):
            words.add(repr(patterns[name].value))
        else:
            words.add(name.lower())
    return ", ".join(sorted(words))


def _syntax_error(exc: lark.exceptions.LarkError, source: str, text: str) -> PropertySyntaxError:
    parser = _parser()
    if isinstance(exc, lark.exceptions.UnexpectedToken):
        tok = exc.token
        if tok.type == "$END":
            lines = text.splitlines() or [""]
            line, col, what = len(lines), len(lines[-1]) + 1, "the end of the text"
        else:
            line, col, what = exc.line, exc.column, repr(str(tok))
        expected = _expected(exc.expected, parser)
    elif isinstance(exc, lark.exceptions.UnexpectedCharacters):
        line, col = exc.line, exc.column
        at = exc.pos_in_stream or 0
        what = repr(text[at]) if at < len(text) else "the end of the text"
        expected = _expected(exc.allowed or set(), parser)
    elif isinstance(exc, lark.exceptions.UnexpectedEOF):
        lines = text.splitlines() or [""]
        line, col, what = len(lines), len(lines[-1]) + 1, "the end of the text"
        expected = _expected(set(exc.expected), parser)
    else:  # pragma: no cover - lark raises only the three above while parsing
        return PropertySyntaxError(f"{source}: {exc}")
    return PropertySyntaxError(f"{source}:{line}:{col}: unexpected {what}; expected {expected}")


def _pos(meta: Any) -> L.Pos:
    return L.Pos(getattr(meta, "line", 1), getattr(meta, "column", 1))


def _unquote(tok: str) -> str:
    body = tok[1:-1]
    return body.encode("utf-8").decode("unicode_escape") if "\\" in body else body


def _meta_text(tok: str) -> str:
    text = tok.split(":", 1)[1].strip()
    if len(text) >= 2 and text[0] == text[-1] == '"':
        return _unquote(text)
    return text


_UNITS = {"us": 1, "ms": 1_000, "s": 1_000_000}


@v_args(meta=True, inline=True)
class _Build(Transformer[Token, Any]):
    """lark tree -> :mod:`yamabico.props.language` objects."""

    def __init__(self, text: str, source: str) -> None:
        super().__init__()
        self.text = text
        self.source = source

    def _slice(self, meta: Any) -> str:
        return " ".join(self.text[meta.start_pos : meta.end_pos].split())

    @v_args(inline=False)
    def start(self, items: list[Any]) -> list[Any]:
        return items

    def hpl_property(self, meta: Any, *items: Any) -> dict[str, Any]:
        out: dict[str, Any] = {"pos": _pos(meta), "name": None, "description": ""}
        for key, value in items[:-2]:
            out[key] = f"{out[key]} {value}".strip() if key == "description" else value
        scope, pattern = items[-2], items[-1]
        start = scope[1] if isinstance(scope, tuple) else meta.start_pos
        out["text"] = " ".join(self.text[start : meta.end_pos].split())
        out["scope"] = scope[0] if isinstance(scope, tuple) else scope
        out["pattern"] = pattern
        return out

    def meta_id(self, meta: Any, _tok: Token, name: Token) -> tuple[str, str]:
        return ("name", str(name))

    def meta_title(self, meta: Any, tok: Token) -> tuple[str, str]:
        return ("title", _meta_text(tok))

    def meta_desc(self, meta: Any, tok: Token) -> tuple[str, str]:
        return ("description", _meta_text(tok))

    def globally(self, meta: Any) -> tuple[L.Scope, int]:
        return L.Scope(L.GLOBALLY), meta.start_pos

    def after(self, meta: Any, p: L.Events) -> tuple[L.Scope, int]:
        return L.Scope(L.AFTER, activator=p), meta.start_pos

    def after_until(self, meta: Any, p: L.Events, q: L.Events) -> tuple[L.Scope, int]:
        return L.Scope(L.AFTER_UNTIL, activator=p, terminator=q), meta.start_pos

    def until(self, meta: Any, q: L.Events) -> tuple[L.Scope, int]:
        return L.Scope(L.UNTIL, terminator=q), meta.start_pos

    def within(self, meta: Any, n: Token, unit: Token) -> int:
        return round(float(n) * _UNITS[str(unit)])

    def absence(self, meta: Any, e: L.Events, w: int | None) -> L.Pattern:
        return L.Pattern(L.ABSENCE, e, within_us=w)

    def existence(self, meta: Any, e: L.Events, w: int | None) -> L.Pattern:
        return L.Pattern(L.EXISTENCE, e, within_us=w)

    def bounded(self, meta: Any, n: Token, e: L.Events, w: int) -> L.Pattern:
        return L.Pattern(L.BOUNDED, e, within_us=w, bound=int(n))

    def response(self, meta: Any, a: L.Events, b: L.Events, w: int | None) -> L.Pattern:
        return L.Pattern(L.RESPONSE, a, b, within_us=w)

    def precedence(self, meta: Any, b: L.Events, a: L.Events, w: int | None) -> L.Pattern:
        return L.Pattern(L.PRECEDENCE, b, a, within_us=w)

    def prevention(self, meta: Any, a: L.Events, b: L.Events, w: int | None) -> L.Pattern:
        return L.Pattern(L.PREVENTION, a, b, within_us=w)

    def events(self, meta: Any, e: L.Event) -> L.Events:
        return L.Events((e,), e.text)

    def disjunction(self, meta: Any, *es: L.Event) -> L.Events:
        return L.Events(tuple(es), self._slice(meta))

    def event(self, meta: Any, topic: Token, alias: str | None, pred: Any) -> L.Event:
        return L.Event(str(topic), alias, pred, self._slice(meta), _pos(meta))

    def alias(self, meta: Any, name: Token) -> str:
        return str(name)

    def predicate(self, meta: Any, e: L.Expr) -> L.Expr:
        return e

    def or_expr(self, meta: Any, *items: L.Expr) -> L.Expr:
        return L.Logic("or", items)

    def and_expr(self, meta: Any, *items: L.Expr) -> L.Expr:
        return L.Logic("and", items)

    def negation(self, meta: Any, e: L.Expr) -> L.Expr:
        return L.Not(e)

    def compare(self, meta: Any, a: L.Expr, op: Token, b: L.Expr) -> L.Expr:
        return L.Compare(str(op), a, b)

    def member(self, meta: Any, a: L.Expr, s: Any) -> L.Expr:
        return s(a, False)  # type: ignore[no-any-return]

    def non_member(self, meta: Any, a: L.Expr, s: Any) -> L.Expr:
        return s(a, True)  # type: ignore[no-any-return]

    def enum(self, meta: Any, *items: L.Expr) -> Any:
        return lambda v, neg: L.InSet(v, items, neg)

    def range(self, meta: Any, lo_tok: Token, lo: L.Expr, hi: L.Expr, hi_tok: Token) -> Any:
        return lambda v, neg: L.InRange(v, lo, hi, lo_tok == "![", hi_tok == "]!", neg)

    def arith(self, meta: Any, a: L.Expr, op: Token, b: L.Expr) -> L.Expr:
        return L.Arith(str(op), a, b)

    def minus(self, meta: Any, a: L.Expr) -> L.Expr:
        if isinstance(a, L.Const) and isinstance(a.value, int | float):
            return L.Const(-a.value)
        return L.Arith("-", L.Const(0), a)

    def number(self, meta: Any, n: Token) -> L.Expr:
        s = str(n)
        return L.Const(float(s) if any(c in s for c in ".eE") else int(s))

    def hex(self, meta: Any, n: Token) -> L.Expr:
        return L.Const(int(str(n), 16))

    def string(self, meta: Any, s: Token) -> L.Expr:
        return L.Const(_unquote(s))

    def true(self, meta: Any) -> L.Expr:
        return L.Const(True)

    def false(self, meta: Any) -> L.Expr:
        return L.Const(False)

    def field(self, meta: Any, *names: Token) -> L.Expr:
        return L.Ref(tuple(str(n) for n in names), None, _pos(meta))

    def var_field(self, meta: Any, var: Token, *names: Token) -> L.Expr:
        return L.Ref(tuple(str(n) for n in names), str(var)[1:], _pos(meta))


def parse(text: str, source: str = "<text>", *, name: str | None = None) -> list[L.Property]:
    """Every property in ``text``; raises :class:`PropertySyntaxError` with file:line:column.

    ``name`` names a text that holds one property (a scenario's ``[[properties]]``).
    Properties with no ``# id:`` are named ``<source stem>:<line>``.
    """
    try:
        tree = _parser().parse(text)
    except lark.exceptions.UnexpectedInput as exc:
        raise _syntax_error(exc, source, text) from None
    raw: list[dict[str, Any]] = _Build(text, source).transform(tree)
    if name is not None and len(raw) != 1:
        raise PropertyError(f"{source}: property {name!r} must hold one property, not {len(raw)}")
    stem = source.rsplit("/", 1)[-1].removesuffix(".props")
    out: list[L.Property] = []
    for r in raw:
        pos: L.Pos = r["pos"]
        out.append(
            L.Property(
                name=name or r["name"] or f"{stem}:{pos.line}",
                text=r["text"],
                scope=r["scope"],
                pattern=r["pattern"],
                description=r["description"] or r.get("title", ""),
                source=source,
                pos=pos,
            )
        )
    return out
