"""Checking parsed TOML against a schema, with errors that name file, key and line.

``tomllib`` gives values but not where they were written; a user who mistyped a
key needs the line. ``Checker`` reads values out of the parsed document and, for
any complaint, finds the key's own line in the text (or its table's), skipping
the rows of multi-line values, and suggests the closest valid key.
"""

from __future__ import annotations

import difflib
import math
import re
from typing import Any

from yamabico.errors import ScenarioError

Key = tuple[str | int, ...]
_HEADER = re.compile(r"^\s*\[\[?\s*([^\]]+?)\s*\]\]?")
_KEY = re.compile(r"^\s*([A-Za-z0-9_\-.\"']+)\s*=")


def _top_level(lines: list[str]) -> list[tuple[int, str]]:
    """The (line number, text) of lines that start outside any value.

    A line inside a multi-line array, inline table or string (such as the rows
    ``  [0, 0, 6, 0],`` of ``walls = [...]``) is part of its key's value, never a
    table header or a key of its own. The text has already parsed as TOML.
    """
    out: list[tuple[int, str]] = []
    depth = 0  # open brackets and braces of a multi-line value
    quote: str | None = None  # the delimiter of the multi-line string we are in
    for no, raw in enumerate(lines, start=1):
        if depth == 0 and quote is None:
            out.append((no, raw))
        i, n = 0, len(raw)
        while i < n:
            if quote is not None:
                if quote == '"""' and raw[i] == "\\":
                    i += 2
                elif raw.startswith(quote, i):
                    i, quote = i + 3, None
                else:
                    i += 1
                continue
            ch = raw[i]
            if ch == "#":
                break
            if raw.startswith(('"""', "'''"), i):
                quote, i = raw[i : i + 3], i + 3
            elif ch == '"':
                i += 1
                while i < n and raw[i] != '"':
                    i += 2 if raw[i] == "\\" else 1
                i += 1
            elif ch == "'":
                end = raw.find("'", i + 1)
                i = n if end < 0 else end + 1
            else:
                if ch in "[{":
                    depth += 1
                elif ch in "]}":
                    depth = max(0, depth - 1)
                i += 1
    return out


def _is_array_table(table: list[str], lines: list[tuple[int, str]]) -> bool:
    """True when ``table`` is an array of tables (``[[...]]``) in this file."""
    name = ".".join(table)
    return any(
        ln.strip().startswith("[[") and ln.strip().strip("[]").strip() == name for _no, ln in lines
    )


class Checker:
    """Reads values out of the parsed TOML; every complaint names file, key and line."""

    def __init__(self, source: str, text: str) -> None:
        self.source = source
        self.lines = _top_level(text.splitlines())

    def fail(self, key: Key, problem: str) -> ScenarioError:
        name = dotted(key)
        line = self.line_of(key)
        where = f"{self.source}:{line}" if line else self.source
        return ScenarioError(f"{where}: {name}: {problem}" if name else f"{where}: {problem}")

    def line_of(self, key: Key) -> int | None:
        """The line where ``key`` is set, or its nearest enclosing table, when it can be known."""
        names = [k for k in key if isinstance(k, str)]
        index = next((k for k in key if isinstance(k, int)), None)
        table: list[str] = []
        counts: dict[str, int] = {}
        best: tuple[int, int] | None = None  # (how many names matched, line)
        for no, raw in self.lines:
            if m := _HEADER.match(raw):
                table = [part.strip().strip("\"'") for part in m.group(1).split(".")]
                name = ".".join(table)
                counts[name] = counts.get(name, -1) + 1
                here = table
            elif m := _KEY.match(raw):
                here = table + [part.strip().strip("\"'") for part in m.group(1).split(".")]
            else:
                continue
            if here != names[: len(here)] or not here:
                continue
            count = counts.get(".".join(table), 0)
            if (
                index is not None
                and table
                and count != index
                and _is_array_table(table, self.lines)
            ):
                continue
            if here == names:
                return no
            if best is None or len(here) >= best[0]:
                best = (len(here), no)
        return best[1] if best else None

    def table(self, value: Any, key: Key, allowed: tuple[str, ...]) -> dict[str, Any]:
        if not isinstance(value, dict):
            raise self.fail(key, f"must be a table, not {kind(value)}")
        for name in value:
            if name not in allowed:
                close = difflib.get_close_matches(name, allowed, n=1)
                hint = (
                    f"; did you mean {close[0]!r}?"
                    if close
                    else f"; valid keys: {', '.join(allowed)}"
                )
                raise self.fail((*key, name), f"unknown key{hint}")
        return value

    def number(
        self, value: Any, key: Key, *, positive: bool = False, nonneg: bool = False
    ) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.fail(key, f"must be a number, not {kind(value)}")
        if not math.isfinite(value):
            raise self.fail(key, f"must be a finite number, not {value}")
        if positive and value <= 0:
            raise self.fail(key, f"must be > 0, not {value}")
        if nonneg and value < 0:
            raise self.fail(key, f"must be >= 0, not {value}")
        return float(value)

    def integer(self, value: Any, key: Key, lo: int, hi: int) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.fail(key, f"must be a whole number, not {kind(value)}")
        if not lo <= value <= hi:
            raise self.fail(key, f"must be {lo}..{hi}, not {value}")
        return value

    def numbers(self, value: Any, key: Key, n: int, what: str) -> list[float]:
        if not isinstance(value, list) or len(value) != n:
            raise self.fail(key, f"must be {what}")
        return [self.number(v, (*key, i)) for i, v in enumerate(value)]

    def string(self, value: Any, key: Key) -> str:
        if not isinstance(value, str):
            raise self.fail(key, f"must be a string, not {kind(value)}")
        return value


def dotted(key: Key) -> str:
    out = ""
    for k in key:
        out += f"[{k}]" if isinstance(k, int) else (f".{k}" if out else k)
    return out


def kind(value: Any) -> str:
    return {dict: "a table", list: "an array", str: "a string", bool: "a boolean"}.get(
        type(value), type(value).__name__
    )
