"""Properties a scenario carries: its ``[[properties]]`` tables.

A scenario TOML may hold::

    [[properties]]
    name = "cd-answers"
    text = 'globally: msg_send as R {dst_name = "CD"} causes msg_send {dst = @R.src} within 500 ms'
    description = "CD answers every change of direction"   # optional

The log carries its scenario's text (the ``scenario.toml`` attachment), so a log
brings its own properties: ``yamabico verify LOG`` checks them by default. This
module reads them from the text alone (trace-only, like the rest of the package);
the scenario loader of ``yamabico/sim`` accepts the same tables.
"""

from __future__ import annotations

import tomllib
from typing import Any

from yamabico.props import language as L
from yamabico.props.api import validate
from yamabico.props.parser import PropertyError, parse

KEYS = ("name", "text", "description")


def tables(raw: Any, source: str) -> list[tuple[str, str, str]]:
    """``(name, text, description)`` of each ``[[properties]]`` table, shape-checked."""
    if raw is None:
        return []
    if not isinstance(raw, list):
        raise PropertyError(f"{source}: 'properties' must be an array of tables ([[properties]])")
    out: list[tuple[str, str, str]] = []
    for i, item in enumerate(raw):
        where = f"{source}: [[properties]] #{i + 1}"
        if not isinstance(item, dict):
            raise PropertyError(f"{where} must be a table with name and text")
        unknown = sorted(set(item) - set(KEYS))
        if unknown:
            raise PropertyError(f"{where}: unknown key {unknown[0]!r} (known: {', '.join(KEYS)})")
        for key in ("name", "text"):
            if not isinstance(item.get(key), str) or not item[key].strip():
                raise PropertyError(f"{where}: '{key}' must be a non-empty string")
        desc = item.get("description", "")
        if not isinstance(desc, str):
            raise PropertyError(f"{where}: 'description' must be a string")
        out.append((item["name"], item["text"], desc))
    return out


def from_scenario(text: str | None, source: str) -> list[L.Property]:
    """The properties of a scenario's TOML text (none if it has none or is not TOML)."""
    if not text:
        return []
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError:
        return []  # the scenario loader reports bad TOML; a log's text was loaded once
    out: list[L.Property] = []
    for name, body, desc in tables(raw.get("properties"), source):
        (prop,) = parse(body, f"{source} [[properties]] {name}", name=name)
        out.append(
            L.Property(prop.name, prop.text, prop.scope, prop.pattern, desc, prop.source, prop.pos)
        )
    return validate(out)
