"""The built-in scenarios shipped in ``yamabico/scenarios/*.toml``."""

from __future__ import annotations

import difflib
from importlib import resources
from pathlib import Path

from yamabico.errors import ScenarioError
from yamabico.sim.scenario import Scenario, load_file, load_text

DEFAULT = "maze"


def _folder() -> resources.abc.Traversable:
    return resources.files("yamabico") / "scenarios"


def names() -> list[str]:
    """The built-in scenario names, sorted."""
    return sorted(p.name[: -len(".toml")] for p in _folder().iterdir() if p.name.endswith(".toml"))


def text(name: str) -> str:
    """The TOML text of built-in ``name``; ScenarioError listing the built-ins if unknown."""
    if name not in names():
        close = difflib.get_close_matches(name, names(), n=1)
        hint = f"did you mean {close[0]!r}? " if close else ""
        raise ScenarioError(
            f"no built-in scenario {name!r}; {hint}built-ins: {', '.join(names())} "
            "(or give the path of a .toml file)"
        )
    return (_folder() / f"{name}.toml").read_text(encoding="utf-8")


def load(name: str) -> Scenario:
    """Load built-in scenario ``name``."""
    return load_text(text(name), f"built-in {name}", default_name=name)


def resolve(spec: str) -> Scenario:
    """A built-in name or the path of a .toml file."""
    looks_like_path = spec.endswith(".toml") or "/" in spec or "\\" in spec
    if looks_like_path or (Path(spec).is_file() and spec not in names()):
        return load_file(spec)
    return load(spec)


def descriptions() -> list[tuple[str, str]]:
    """(name, one-line description) of every built-in."""
    out = []
    for name in names():
        s = load(name)
        out.append((name, s.description.splitlines()[0] if s.description else ""))
    return out
