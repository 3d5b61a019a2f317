"""The scenario loader's [timing] table: declared timing, and every mistake with file:line."""

from __future__ import annotations

from pathlib import Path

import pytest

from yamabico.errors import ScenarioError
from yamabico.kernel import CostModel
from yamabico.sim.build import scaled_costs
from yamabico.sim.recording import record
from yamabico.sim.scenario import load_text
from yamabico.sim.timingtable import ChainConfig, TimingConfig
from yamabico.timing import Declared, spec_from_text
from yamabico.trace.reader import open_log

MINIMAL = """name = "mini"
[world]
walls = [[0, 0, 10, 0], [10, 0, 10, 10]]
[robot]
start = [1.0, 1.0, 90]
"""
TIMED = (
    MINIMAL
    + """[timing.SONAR]
wcet_us = 1200
period_us = 100000
deadline_us = 20000
[timing.FLW]
min_interarrival_us = 50000
jitter_us = 300
[[timing.chains]]
path = ["SONAR", "FLW", "CD"]
deadline_us = 150000
"""
)


def test_a_timing_table_is_loaded() -> None:
    s = load_text(TIMED, "t.toml")
    assert s.timing["SONAR"] == TimingConfig(1200, 100000, None, 0, 20000)
    assert s.timing["FLW"] == TimingConfig(None, None, 50000, 300, None)
    assert s.chains == (ChainConfig(("SONAR", "FLW", "CD"), 150000, None),)


def test_the_analysis_reads_the_same_table_from_the_text() -> None:
    spec = spec_from_text(TIMED)
    assert spec.processes["SONAR"] == Declared(1200, 100000, None, 0, 20000)
    assert spec.chains[0].path == ("SONAR", "FLW", "CD")


def test_a_scenario_without_timing_has_none() -> None:
    s = load_text(MINIMAL, "m.toml")
    assert s.timing == {} and s.chains == ()


@pytest.mark.parametrize(
    ("table", "error"),
    [
        ("[timing.SONARR]\nwcet_us = 5\n", r"^t.toml:6: timing.SONARR: no process 'SONARR'; did"),
        ("[timing.SONAR]\nperiod_us = 0\n", r"^t.toml:7: timing.SONAR.period_us: must be > 0"),
        ("[timing.SONAR]\nperiod_us = -5\n", r"^t.toml:7: timing.SONAR.period_us: must be > 0"),
        (
            "[timing.FLW]\nmin_interarrival_us = -1\n",
            r"^t.toml:7: timing.FLW.min_interarrival_us: must be > 0",
        ),
        ("[timing.FLW]\njitter_us = -1\n", r"^t.toml:7: timing.FLW.jitter_us: must be >= 0"),
        ("[timing.FLW]\nwcet_us = 1.5\n", r"^t.toml:7: timing.FLW.wcet_us: must be a whole"),
        ("[timing.FLW]\nperiod = 5\n", r"^t.toml:7: timing.FLW.period: unknown key; did you"),
        (
            "[timing.FLW]\nperiod_us = 5\nmin_interarrival_us = 5\n",
            r"^t.toml:6: timing.FLW: give period_us or min_interarrival_us, not both",
        ),
        (
            '[[timing.chains]]\npath = ["SONAR", "FLX"]\n',
            r"^t.toml:7: timing.chains\[0\].path: no process 'FLX'; did you mean 'FLW'",
        ),
        ('[[timing.chains]]\npath = ["SONAR"]\n', r"^t.toml:7: timing.chains\[0\].path: must"),
        (
            '[[timing.chains]]\npath = ["FLW", "CD", "FLW"]\n',
            r"^t.toml:7: timing.chains\[0\].path: names a process twice",
        ),
    ],
)
def test_bad_timing_is_an_error_with_file_and_line(table: str, error: str) -> None:
    with pytest.raises(ScenarioError, match=error):
        load_text(MINIMAL + table, "t.toml")


def test_the_analysis_scales_the_context_switch_with_the_clock_as_the_kernel_does() -> None:
    spec = spec_from_text(MINIMAL + "[pus.brain]\nclock_mhz = 2.0\n")
    assert spec.switch_us == {"brain": scaled_costs(2.0).switch_us}
    assert scaled_costs(1.0).switch_us == CostModel().switch_us == 30


def test_a_timing_table_changes_no_event_of_the_run(tmp_path: Path) -> None:
    plain = 'name = "relay"\n[run]\nduration_s = 2\n[kernel]\ndemo = "relay"\n'
    timed = plain + "[timing.PARENT]\nwcet_us = 500\nperiod_us = 500000\ndeadline_us = 9000\n"
    logs = []
    for i, text in enumerate((plain, timed)):
        path = tmp_path / f"{i}.mcap"
        record(load_text(text, f"{i}.toml"), 0, path)
        with open_log(path) as log:
            logs.append((list(log.events()), log.scenario_text))
    assert logs[0][0] == logs[1][0] and len(logs[0][0]) > 100
    assert logs[1][1] == timed  # the table travels with the log, for yamabico timing
