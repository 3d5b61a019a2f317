"""User-facing errors: each says what went wrong and what to do; the CLI exits 2."""

from __future__ import annotations


class YamabicoError(Exception):
    """A user's mistake (bad file, bad flag, bad scenario): one line, exit code 2."""

    exit_code = 2


class NotALogError(YamabicoError):
    """The file is not a readable yamabico log."""


class ScenarioError(YamabicoError):
    """A scenario file is malformed."""


class MachineError(YamabicoError):
    """A machine is configured wrongly (unknown PU, duplicate pid, change after boot)."""
