"""The [timing] table as the analysis reads it from a log's scenario text."""

from __future__ import annotations

import pytest

from yamabico.timing import ChainSpec, Declared, TimingError, spec_from_text


def test_no_text_no_timing() -> None:
    assert spec_from_text(None).processes == {}
    assert spec_from_text('name = "x"\n').chains == ()


def test_a_table_is_read() -> None:
    spec = spec_from_text(
        "[timing.A]\nwcet_us = 5\nperiod_us = 10\n"
        '[[timing.chains]]\npath = ["A", "B"]\nlink_us = 7\n'
    )
    assert spec.processes == {"A": Declared(wcet_us=5, period_us=10)}
    assert spec.chains == (ChainSpec(("A", "B"), None, 7),)
    assert spec.chains[0].name == "A->B"


@pytest.mark.parametrize(
    ("text", "error"),
    [
        ("[timing.A]\nperiod_us = 0\n", "timing.A: must be a whole number >= 1, not 0"),
        ("[timing.A]\nwcet_us = -3\n", "timing.A: must be a whole number >= 1"),
        ("[timing.A]\nperiod = 3\n", "timing.A.period: unknown key"),
        ("[timing.A]\nperiod_us = 3\nmin_interarrival_us = 3\n", "not both"),
        ("timing = 3\n", "timing: must be a table"),
        ('[[timing.chains]]\npath = ["A"]\n', "must name two or more"),
        ("[timing\n", "not valid TOML"),
    ],
)
def test_unusable_tables_are_errors(text: str, error: str) -> None:
    with pytest.raises(TimingError, match=error):
        spec_from_text(text, "log.mcap")
