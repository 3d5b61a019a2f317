"""The scenario loader: pinned world format, standard defaults, errors with file, key and line."""

from __future__ import annotations

import math

import pytest

from yamabico.errors import ScenarioError
from yamabico.sim import builtins
from yamabico.sim.scenario import ROBOT_PROCESSES, load_file, load_text

MINIMAL = """
name = "mini"
[world]
walls = [[0, 0, 10, 0], [10, 0, 10, 10]]
exit = [9.0, 9.0, 0.6]
[robot]
start = [1.0, 1.0, 90]
"""


def test_world_and_robot_alone_run_the_standard_robot() -> None:
    s = load_text(MINIMAL, "mini.toml")
    assert s.name == "mini" and s.world is not None and len(s.world.walls) == 2
    assert s.start is not None and math.isclose(s.start.theta, math.pi / 2)
    assert list(s.pus) == ["brain", "sonar", "leg"]
    assert s.processes == ROBOT_PROCESSES
    assert [(j.t_us, j.process, j.data) for j in s.jobs] == [(0, "WALW", b"\x00")]
    assert s.duration_us == 900_000_000


def test_optional_tables_override_the_defaults() -> None:
    s = load_text(
        MINIMAL
        + "[pus.brain]\npool_bytes = 512\n[processes.FLW]\npriority = 99\nparams = { tol_cm = 2 }\n"
        + '[[jobs]]\nt_s = 1.5\nprocess = "WALW"\ndata = "01"\n',
        "x.toml",
    )
    assert s.pus["brain"].pool_bytes == 512 and s.pus["sonar"].pool_bytes == 1024
    assert s.processes["FLW"].priority == 99 and s.processes["FLW"].params["tol_cm"] == 2
    assert [(j.t_us, j.data) for j in s.jobs] == [(1_500_000, b"\x01")]


def test_a_typo_names_file_key_line_and_the_closest_key() -> None:
    text = MINIMAL.replace("start = ", "strat = ")
    with pytest.raises(ScenarioError) as err:
        load_text(text, "maze.toml")
    assert str(err.value) == "maze.toml:7: robot.strat: unknown key; did you mean 'start'?"


def test_a_bad_value_names_its_key_and_line() -> None:
    with pytest.raises(ScenarioError, match=r"^x.toml:5: world.exit: must be \[x, y, r\]$"):
        load_text(MINIMAL.replace("[9.0, 9.0, 0.6]", "[9.0, 9.0]"), "x.toml")
    with pytest.raises(ScenarioError, match=r"jobs\[0\].process: no process 'WALLW'; did you mean"):
        load_text(MINIMAL + '[[jobs]]\nt_s = 0\nprocess = "WALLW"\n', "x.toml")


def test_bad_toml_and_missing_tables_are_scenario_errors() -> None:
    with pytest.raises(ScenarioError, match=r"^x.toml:2: not valid TOML: .*line 2"):
        load_text("name = 'a'\nwalls = [1,,2]\n", "x.toml")
    with pytest.raises(ScenarioError, match=r"missing \[world\]"):
        load_text('name = "a"\n', "x.toml")
    with pytest.raises(ScenarioError, match="would touch a wall"):
        load_text(MINIMAL.replace("[1.0, 1.0, 90]", "[1.0, 0.1, 90]"), "x.toml")


def test_a_missing_file_is_a_scenario_error(tmp_path: object) -> None:
    with pytest.raises(ScenarioError, match="no such scenario file"):
        load_file("/nonexistent/x.toml")


def test_a_kernel_demo_has_no_world() -> None:
    s = load_text('name = "r"\n[kernel]\ndemo = "relay"\n', "r.toml")
    assert s.world is None and s.demo == "relay" and list(s.pus) == ["brain", "io"]
    with pytest.raises(ScenarioError, match="unknown demo"):
        load_text('[kernel]\ndemo = "nope"\n', "r.toml")


def test_every_built_in_loads_and_unknown_names_list_them() -> None:
    names = builtins.names()
    assert {"corridor", "l-corner", "right-turn", "dead-end", "crossing", "maze", "relay"} <= set(
        names
    )
    for name in names:
        assert builtins.load(name).name == name
    with pytest.raises(ScenarioError, match="built-ins: corridor, crossing"):
        builtins.resolve("nope")


MULTILINE = """name = "multi"
[world]
walls = [
  [0, 0, 6, 0],   # rows of a multi-line array are not table headers
  [6, 0, 6, 6],
  [6, 6, 0, 6],
]
exit = [5, 5, 0.6]
[robot]
start = [1, 1.1, 0]
"""


def test_a_key_after_a_multi_line_array_gets_its_own_line() -> None:
    with pytest.raises(ScenarioError) as err:
        load_text(MULTILINE.replace("exit = ", "exti = "), "m.toml")
    assert str(err.value) == "m.toml:8: world.exti: unknown key; did you mean 'exit'?"
    with pytest.raises(ScenarioError) as err:
        load_text(MULTILINE.replace("[5, 5, 0.6]", "[5, 5, 0]"), "m.toml")
    assert str(err.value) == "m.toml:8: world.exit: the radius must be > 0, not 0.0"


def test_brackets_inside_values_and_strings_do_not_open_tables() -> None:
    described = 'name = "multi"\ndescription = """a [fake]\n[robot]\nheader"""\n'
    text = MULTILINE.replace('name = "multi"\n', described).replace("exit = ", "exti = ")
    with pytest.raises(ScenarioError) as err:
        load_text(text, "m.toml")
    assert str(err.value) == "m.toml:11: world.exti: unknown key; did you mean 'exit'?"
    text = MULTILINE.replace(
        "[robot]\nstart = [1, 1.1, 0]", "[robot]\nstart = [\n  1,\n  1.1,\n  0]\nradius = 0.2"
    )
    with pytest.raises(ScenarioError) as err:
        load_text(text, "m.toml")
    assert str(err.value).startswith("m.toml:14: robot.radius: unknown key")
    text = MULTILINE.replace("  [6, 6, 0, 6],\n", "  [6, 6, 0, 6],\n  [1],\n")
    with pytest.raises(ScenarioError) as err:
        load_text(text, "m.toml")
    assert str(err.value) == "m.toml:3: world.walls[3]: must be [x1, y1, x2, y2]"
