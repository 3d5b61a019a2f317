"""docs/scenarios.md and docs/programs.md agree with the code they describe.

Every TOML block of the scenario page loads with the project's loader; the complete
example records, escapes its maze and follows the rules the page lists; the error lines
are what the CLI prints; the tables of keys, built-ins, channels, processes and
parameters match the code. Each check is a function that returns its problems, so each
is run on the pages and on a planted fault.
"""

from __future__ import annotations

import contextlib
import dataclasses
import inspect
import io
import math
import os
import re
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import msgspec
import pytest

from yamabico.cli import main
from yamabico.errors import ScenarioError
from yamabico.programs import protocol as p
from yamabico.sim import build as wiring
from yamabico.sim import builtins
from yamabico.sim import scenario as loader
from yamabico.sim.channels import MOTION, POSE, SCHEMAS, WORLD, ListObserver
from yamabico.sim.recording import record
from yamabico.sim.scenario import Scenario, load_file, load_text
from yamabico.trace.events import Event, MsgSend
from yamabico.trace.reader import open_log
from yamabico.trace.sink import ListSink, NullSink
from yamabico.verify.api import verify_log

DOCS = Path(__file__).resolve().parents[2] / "docs"
SCENARIOS = (DOCS / "scenarios.md").read_text(encoding="utf-8")
PROGRAMS = (DOCS / "programs.md").read_text(encoding="utf-8")
EXAMPLE = "my-first-maze.toml"
US = 1_000_000

Table = Mapping[str, tuple[str, int, Any, tuple[str, ...], tuple[str, ...]]]

# Mistakes made in the complete example, as (old, new) replacements; the page must
# show exactly the error line each one prints.
MISTAKES: list[tuple[str, str]] = [
    ("start = [", "strat = ["),
    ("[robot]", "[robots]"),
    ("[robot]\n", '[robot]\ncolour = "red"\n'),
    ("[6, 0, 6, 6],", "[6, 0, 6],"),
    ("exit = [5, 5, 0.6]", "exit = [5, 5, 0]"),
    ("exit = [5, 5, 0.6]", "exti = [5, 5, 0.6]"),  # a key after a multi-line array
    ("start = [1, 1.1, 0]", "start = [0.1, 1.1, 0]"),
    ("duration_s = 180", 'duration_s = "3 min"'),
    ("[robot]\n", "[processes.MNTF]\npriority = 5\n\n[robot]\n"),
    ("[robot]\n", '[[jobs]]\nt_s = 0\nprocess = "WALLW"\n\n[robot]\n'),
    ("[0, 0, 6, 0],", "[0, 0, 6, 0]"),
]


# -- reading the pages -------------------------------------------------------------


def blocks(page: str, lang: str) -> list[str]:
    """The fenced code blocks of language ``lang``."""
    return re.findall(rf"```{lang}\n(.*?)```", page, flags=re.S)


def section(page: str, heading: str) -> str:
    """The text under ``heading`` up to the next heading of its level or higher."""
    level = len(heading) - len(heading.lstrip("#"))
    out: list[str] = []
    found = fence = False
    for line in page.splitlines():
        if line.startswith("```"):
            fence = not fence
        elif not fence and line.startswith("#"):
            depth = len(line) - len(line.lstrip("#"))
            if found and depth <= level:
                break
            if line == heading:
                found = True
                continue
        if found:
            out.append(line)
    return "\n".join(out)


def example(page: str) -> str:
    """The complete example's TOML."""
    return next(b for b in blocks(page, "toml") if 'name = "my-first-maze"' in b)


def error_lines(page: str) -> list[str]:
    """The ``error:`` lines shown under "When a file is wrong"."""
    text = "".join(blocks(section(page, "## When a file is wrong"), "text"))
    return [line for line in text.splitlines() if line.startswith("error: ")]


# -- running the code ----------------------------------------------------------------


def cli(argv: list[str]) -> tuple[int, str, str]:
    """Run ``yamabico ARGV``: (exit code, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    code: Any = 0
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            main(argv)
        except SystemExit as exc:
            code = exc.code
    return (code if isinstance(code, int) else 0), out.getvalue(), err.getvalue()


def produced_errors(page: str, folder: Path) -> list[str]:
    """The error lines the CLI prints for each of MISTAKES (and three more) in ``folder``."""
    good = example(page)
    path = folder / EXAMPLE
    out: list[str] = []

    def attempt(text: str | None, name: str = EXAMPLE) -> None:
        path.unlink(missing_ok=True)
        if text is not None:
            path.write_text(text, encoding="utf-8")
        code, _out, err = cli(["record", name, "--quiet", "-o", str(folder / "x.mcap")])
        assert code == 2, err
        out.append(err.strip())

    for old, new in MISTAKES:
        assert good.count(old) == 1, old
        attempt(good.replace(old, new))
    attempt(good.split("[robot]")[0])  # no [robot] table
    attempt(None)  # no file
    attempt(None, "mazee")  # a misspelt built-in
    return out


def run_in_memory(s: Scenario, seed: int = 0) -> tuple[str, list[Event], ListObserver]:
    """Run ``s`` into lists: (run_end reason, events, samples)."""
    sink, obs = ListSink(), ListObserver()
    run = wiring.build(s, seed, sink=sink, observer=obs)
    return run.run(), sink.events, obs


def messages(events: Iterable[Event], table: Table) -> list[tuple[int, str, str, bytes]]:
    """(t, src, dst, data) of every message, by process name (RCS for pid 0)."""
    names = {(pu, pid): name for name, (pu, pid, *_rest) in table.items()}
    return [
        (
            e.t,
            names.get((e.src_pu, e.src_pid), "RCS"),
            names.get((e.dst_pu, e.dst_pid), "?"),
            bytes.fromhex(e.data),
        )
        for e in events
        if isinstance(e, MsgSend)
    ]


def rules_seen(events: Iterable[Event]) -> list[str]:
    """The rules e3, e4, e5 in the order WALW applied them, from the trace."""
    seen: list[str] = []
    watched = False
    for _t, src, dst, data in messages(events, wiring.ROBOT):
        if (src, dst, data[:1]) == ("FLW", "WALW", b"\x01"):
            seen.append("e3")  # <1 back>: the left wall disappeared
        elif (src, dst, data[:1]) == ("SONAR", "WALW", bytes([p.S_WATCH])):
            watched = True  # a wall ahead: the next turn is e4 or e5
        elif watched and (src, dst, data[:1]) == ("WALW", "LEG", bytes([p.L_TURN])):
            seen.append("e5" if abs(p.get_s16(data, 1)) > 1350 else "e4")
            watched = False
    return seen


# -- the checks ------------------------------------------------------------------------


def toml_problems(page: str) -> list[str]:
    """Every ```toml block must load with the scenario loader."""
    out: list[str] = []
    found = blocks(page, "toml")
    if not found:
        return ["no toml blocks"]
    for i, text in enumerate(found, start=1):
        try:
            load_text(text, f"toml block {i}")
        except ScenarioError as exc:
            out.append(str(exc))
    return out


def default_problems(page: str) -> list[str]:
    """The "all the defaults" block must load to the same set-up as the smallest one."""
    (small_text,) = blocks(section(page, "## The smallest scenario"), "toml")
    (full_text,) = blocks(section(page, "## All the defaults, written out"), "toml")
    small = load_text(small_text, "smallest")
    full = dataclasses.replace(
        load_text(full_text, "defaults"),
        name=small.name,
        text=small.text,
        source=small.source,
        description=small.description,
    )
    return [
        f.name
        for f in dataclasses.fields(Scenario)
        if getattr(full, f.name) != getattr(small, f.name)
    ]


def key_problems(page: str) -> list[str]:
    """Every key the loader accepts must be named on the page."""
    keys = set(loader._TOP) | {k for ks in loader._TABLES.values() for k in ks}
    return sorted(k for k in keys if f"`{k}`" not in page)


def builtin_problems(page: str, reasons: Mapping[str, str]) -> list[str]:
    """The built-ins table must list every built-in with the run_end reason it ends with."""
    text = section(page, "## The built-in scenarios")
    rows = re.findall(r"^\| `([\w.-]+)`[^|]*\|[^|]*\|[^|]*\| `(\w+)`", text, flags=re.M)
    shown = dict(rows)
    out = [f"{n}: not in the table" for n in reasons if n not in shown]
    out += [f"{n}: not a built-in" for n in shown if n not in reasons]
    out += [
        f"{n}: ends with {reasons[n]}, the page says {r}"
        for n, r in shown.items()
        if n in reasons and reasons[n] != r
    ]
    return out


def channel_problems(page: str) -> list[str]:
    """Each /sim channel's section must name exactly the fields of its struct."""
    out: list[str] = []
    for topic, struct in SCHEMAS.items():
        text = section(page, f"### `{topic}`")
        if not text:
            out.append(f"{topic}: no section")
            continue
        fields = {f.name for f in msgspec.structs.fields(struct)}
        cells = re.findall(r"^\| ([^|]*)\|", text, flags=re.M)
        shown = {name for cell in cells for name in re.findall(r"`(\w+)`", cell)}
        out += [f"{topic}: field {name} not shown" for name in sorted(fields - shown)]
        out += [f"{topic}: {name} is not a field" for name in sorted(shown - fields)]
    return out


def error_problems(page: str, produced: list[str]) -> list[str]:
    """The page must show exactly the error lines the CLI prints."""
    shown = error_lines(page)
    out = [f"not on the page: {line}" for line in produced if line not in shown]
    out += [f"not printed: {line}" for line in shown if line not in produced]
    return out


def rule_problems(page: str, seen: list[str]) -> list[str]:
    """The rules the complete example's walk-through lists must be the ones applied."""
    text = section(page, "## A complete example to copy")
    listed = re.findall(r"\*\*(e\d)\*\*", text)
    return [] if listed == seen else [f"the page lists {listed}, the run applied {seen}"]


def walk_problems(reason: str, t_end_us: int, obs: ListObserver, s: Scenario) -> list[str]:
    """The complete example must reach its exit at about 77 s and never touch a wall."""
    out: list[str] = []
    if reason != "exit":
        out.append(f"ended with {reason}, not exit")
    if abs(t_end_us / US - 77) > 5:
        out.append(f"ended at {t_end_us / US:.1f} s, not about 77 s")
    if any(m.command == "contact" for m in obs.of(MOTION)):
        out.append("touched something")
    assert s.world is not None
    closest = min(s.world.clearance(q.x, q.y) for q in obs.of(POSE))
    if closest <= s.robot_radius:
        out.append(f"came {closest:.3f} m from a wall")
    return out


def process_table_problems(page: str) -> list[str]:
    """The pid/priority tables must match the wiring of the robot and of the relay demo."""
    rows = {
        m[0]: m[1:]
        for m in re.findall(
            r"^\| `([A-Z]+)` \| (\w+) \| (\d+) \| (\d+) \| ([^|]*)\| ([^|]*)\| `([^`]+)` \|",
            page,
            flags=re.M,
        )
    }
    out: list[str] = []
    for table, procs in (
        (wiring.ROBOT, loader.ROBOT_PROCESSES),
        (wiring.RELAY, loader.RELAY_PROCESSES),
    ):
        for name, (pu, pid, program, children, servers) in table.items():
            if name not in rows:
                out.append(f"{name}: no row")
                continue
            r_pu, r_pid, r_prio, r_children, r_servers, r_path = rows[name]
            module = program.__module__.rsplit(".", 1)[1]
            want = (pu, pid, procs[name].priority, list(children), list(servers))
            got = (
                r_pu,
                int(r_pid),
                int(r_prio),
                re.findall(r"`(\w+)`", r_children),
                re.findall(r"`(\w+)`", r_servers),
            )
            if got != want:
                out.append(f"{name}: the page says {got}, the code {want}")
            if r_path != f"yamabico/programs/{module}.py":
                out.append(f"{name}: runs yamabico/programs/{module}.py, not {r_path}")
    return out


def code_params() -> dict[tuple[str, str], float]:
    """(process, parameter) -> default, read from each program's ``params.get`` calls."""
    out: dict[tuple[str, str], float] = {}
    for name, (_pu, _pid, program, *_rest) in {**wiring.ROBOT, **wiring.RELAY}.items():
        for key, default in re.findall(r'\.get\("(\w+)", ([-0-9.]+)\)', inspect.getsource(program)):
            out[(name, key)] = float(default)
    return out


def derived_params() -> dict[tuple[str, str], float]:
    """(process, parameter) -> value the standard scenario hands to the process."""
    standard = builtins.load("corridor")
    return {
        (name, key): float(value)
        for name, params in wiring._robot_params(standard).items()
        for key, value in params.items()
    }


def param_problems(page: str) -> list[str]:
    """The parameter tables must list every parameter, its default and where it comes from."""
    rows = re.findall(
        r"^\| `([A-Z]+)` \| `(\w+)` \| ([-0-9.]+) \| [^|]*\| ([^|]*)\|", page, flags=re.M
    )
    shown = {(n, k): float(d) for n, k, d, _src in rows}
    from_scenario = {(n, k) for n, k, _d, src in rows if src.strip().startswith("`[")}
    code, derived = code_params(), derived_params()
    out = [f"{n}.{k}: not on the page" for n, k in sorted(set(code) - set(shown))]
    out += [f"{n}.{k}: not a parameter" for n, k in sorted(set(shown) - set(code))]
    out += [
        f"{n}.{k}: default {code[n, k]:g}, the page says {shown[n, k]:g}"
        for n, k in sorted(set(code) & set(shown))
        if not math.isclose(code[n, k], shown[n, k])
    ]
    out += [f"{n}.{k}: taken from the scenario" for n, k in sorted(set(derived) - from_scenario)]
    out += [
        f"{n}.{k}: not taken from the scenario" for n, k in sorted(from_scenario - set(derived))
    ]
    out += [
        f"{n}.{k}: the standard set-up hands {v:g}, not the default {code[n, k]:g}"
        for (n, k), v in sorted(derived.items())
        if (n, k) in code and not math.isclose(v, code[n, k])
    ]
    return out


def output_rows(page: str, heading: str) -> set[tuple[int | None, str]]:
    """(key, to) of every message in the output table of the process under ``heading``."""
    text = section(section(page, heading), "### Output messages")
    out: set[tuple[int | None, str]] = set()
    for cell, to in re.findall(r"^\| ((?:`<[^`]*>`(?:, )?)+) \| ([^|]+) \|", text, flags=re.M):
        for msg in re.findall(r"`<([^`]*)>`", cell):
            key = msg.split()[0] if msg.strip() else None
            out.add((None if key is None else int(key), to.strip()))
    return out


def output_problems(page: str, heading: str, sent: Iterable[tuple[str, bytes]]) -> list[str]:
    """Each (destination, data) a process sent must be a row of its output table.

    A message to the parent (WALW) matches a row addressed to "the parent" or "the sender".
    """
    rows = output_rows(page, heading)
    out: list[str] = []
    for dst, data in sent:
        key = data[0] if data else None
        ok = any(
            k == key
            and (to == dst or (dst == "WALW" and to.startswith(("the parent", "the sender"))))
            for k, to in rows
        )
        shown = f"<{key}> to {dst}" if key is not None else f"< > to {dst}"
        if not ok and f"not on the page: {shown}" not in out:
            out.append(f"not on the page: {shown}")
    return out


def flw_stopped_in_a_curve() -> list[tuple[str, bytes]]:
    """What FLW sends in the corridor when a job stops it half way along its first curve."""
    base = builtins.load("corridor")
    _reason, events, _obs = run_in_memory(base)
    sent = messages(events, wiring.ROBOT)
    t_call = next(t for t, src, dst, _d in sent if (src, dst) == ("FLW", "CD"))
    t_done = next(t for t, src, dst, _d in sent if (src, dst) == ("CD", "FLW") and t > t_call)
    job = loader.Job((t_call + t_done) // 2, "FLW", b"\x01")
    s = dataclasses.replace(base, jobs=(*base.jobs, job))
    _reason, events, _obs = run_in_memory(s)
    return [(dst, data) for _t, src, dst, data in messages(events, wiring.ROBOT) if src == "FLW"]


#: The paper's functions: WALW's a) to e) and e1 to e5, FLW's a) and b1) to b4).
RULES = ("a)", "b)", "c)", "d)", "e)", "e1", "e2", "e3", "e4", "e5", "b1)", "b2)", "b3)", "b4)")


def rule_row_problems(page: str) -> list[str]:
    """Each of the paper's functions must have a table row that says what the code does."""
    rows = set(re.findall(r"^\| (e[1-5]|b[1-4]\)|[a-e]\))[ |]", page, flags=re.M))
    return [r for r in RULES if r not in rows]


#: OCR misreadings that the page's quotes repair beyond the spacing (after ``letters``).
OCR_REPAIRS = {"chi1iren": "chi1dren", "tfaprocess": "ifaprocess"}


def letters(text: str) -> str:
    """Lower-case letters and digits only, l read as 1: the OCR spaces and confuses them."""
    return re.sub(r"[^a-z0-9]", "", text.lower()).replace("l", "1")


def quotes(page: str) -> list[str]:
    """The double-quoted passages (12 characters or more) of prose, tables and block quotes."""
    units: list[str] = []
    for para in re.split(r"\n\s*\n", page):
        lines = [re.sub(r"^> ?", "", line) for line in para.splitlines()]
        if lines and lines[0].startswith("|"):
            units += lines  # a quote never spans two table rows
        else:
            units.append(" ".join(lines))
    return [q for unit in units for q in re.findall(r'"([^"]*)"', unit) if len(q) >= 12]


def quote_problems(page: str, paper: str) -> list[str]:
    """Every quote (each part between ``[...]``) must be in the paper, spacing aside."""
    text = letters(paper)
    for bad, good in OCR_REPAIRS.items():
        text = text.replace(bad, good)
    return [
        part
        for quote in quotes(page)
        for part in quote.split("[...]")
        if letters(part) and letters(part) not in text
    ]


# -- fixtures --------------------------------------------------------------------------


@pytest.fixture(scope="module")
def first_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The complete example recorded to its end, where the page's reader snippet looks."""
    path = tmp_path_factory.mktemp("first") / "logs" / "my-first-maze-s0.mcap"
    path.parent.mkdir()
    summary = record(load_text(example(SCENARIOS), EXAMPLE), 0, path)
    assert summary.path == path
    return path


@pytest.fixture(scope="module")
def first_events(first_log: Path) -> list[Event]:
    with open_log(first_log) as log:
        return list(log.events())


def paper_candidates() -> list[Path]:
    """Where the paper's OCR text may be: $YAMABICO_PAPER, or a ``shared/paper`` folder
    beside the repository or beside any folder above it (a worktree's)."""
    named = os.environ.get("YAMABICO_PAPER")
    if named:
        return [Path(named)]
    here = Path(__file__).resolve()
    found: list[Path] = []
    for folder in here.parents[2:]:
        found += sorted((folder / "shared" / "paper").glob("yamabico9-*.txt"))
    return found


@pytest.fixture(scope="module")
def paper_text() -> str:
    found = [p for p in paper_candidates() if p.is_file()]
    if not found:
        pytest.skip(
            "the paper's quotes are not checked: set YAMABICO_PAPER to the path of its OCR "
            "text (yamabico9-rcs-concurrent-processes.txt) to check them"
        )
    return found[0].read_text(encoding="utf-8")


@pytest.fixture(scope="module")
def builtin_reasons() -> dict[str, str]:
    return {n: wiring.build(builtins.load(n), 0, sink=NullSink()).run() for n in builtins.names()}


# -- the scenario page ------------------------------------------------------------------


def test_every_toml_block_on_the_page_loads() -> None:
    assert len(blocks(SCENARIOS, "toml")) >= 5
    assert toml_problems(SCENARIOS) == []


def test_a_toml_block_with_a_typo_is_caught() -> None:
    planted = SCENARIOS + "\n```toml\n[world]\nwalls = []\n[robot]\nstrat = [1, 1, 0]\n```\n"
    (problem,) = toml_problems(planted)
    assert "robot.strat: unknown key; did you mean 'start'?" in problem


def test_the_defaults_written_out_are_the_defaults() -> None:
    assert default_problems(SCENARIOS) == []
    planted = SCENARIOS.replace("[processes.CD]\npriority = 35", "[processes.CD]\npriority = 36")
    assert default_problems(planted) == ["processes"]
    planted = SCENARIOS.replace(
        "per_byte_us = 1040\n\n[processes", "per_byte_us = 1000\n\n[processes"
    )
    assert default_problems(planted) == ["links"]


def test_every_key_of_the_loader_is_on_the_page() -> None:
    assert key_problems(SCENARIOS) == []
    assert key_problems(SCENARIOS.replace("`half_width_deg`", "half_width_deg")) == [
        "half_width_deg"
    ]


def test_the_built_ins_table_lists_each_with_how_it_ends(builtin_reasons: dict[str, str]) -> None:
    assert builtin_problems(SCENARIOS, builtin_reasons) == []
    planted = re.sub(r"^\| `stop` .*\n", "", SCENARIOS, flags=re.M)
    assert builtin_problems(planted, builtin_reasons) == ["stop: not in the table"]
    planted = SCENARIOS.replace("| e4 | `exit` |", "| e4 | `duration` |")
    assert builtin_problems(planted, builtin_reasons) == [
        "right-turn: ends with exit, the page says duration"
    ]


def test_the_channel_sections_name_exactly_the_recorded_fields() -> None:
    assert channel_problems(SCENARIOS) == []
    planted = SCENARIOS.replace("| `t_echo` |", "| `echo_t` |")
    assert channel_problems(planted) == [
        "/sim/sonar: field t_echo not shown",
        "/sim/sonar: echo_t is not a field",
    ]


def test_the_error_lines_are_what_the_cli_prints(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    produced = produced_errors(SCENARIOS, tmp_path)
    assert error_problems(SCENARIOS, produced) == []
    line = "error: my-first-maze.toml:30: robot.strat: unknown key; did you mean 'start'?"
    planted = SCENARIOS.replace(line, line.replace(":30:", ":31:"))
    assert error_problems(planted, produced) == [
        f"not on the page: {line}",
        f"not printed: {line.replace(':30:', ':31:')}",
    ]


def test_the_five_second_run_prints_what_the_page_shows(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    Path(EXAMPLE).write_text(example(SCENARIOS), encoding="utf-8")
    code, out, err = cli(["record", EXAMPLE, "--duration", "5", "-o", "first-5s.mcap"])
    assert code == 0, err
    (shown,) = [b for b in blocks(SCENARIOS, "text") if "--duration 5" in b]
    for prefix in ("scenario ", "run_end ", "output "):
        (line,) = [x for x in out.splitlines() if x.startswith(prefix)]
        assert line in shown.splitlines()
    with open_log(tmp_path / "first-5s.mcap") as log:
        topics = {topic for topic, _t, _o in log.channel_messages()}
        last = list(log.events())[-1]
        assert log.complete and log.metadata["scenario"] == "my-first-maze"
    assert topics == {"/sim/world", "/sim/pose", "/sim/sonar", "/sim/motion"} | {
        f"/foxglove/{name}" for name in ("scene", "tf", "pose", "log")
    }
    assert last.t == 5 * US


def test_the_complete_example_escapes_as_the_page_says(
    first_log: Path, first_events: list[Event]
) -> None:
    s = load_text(example(SCENARIOS), EXAMPLE)
    obs = ListObserver()
    with open_log(first_log) as log:
        for topic, t_us, obj in log.channel_messages(SCHEMAS):
            obs.sample(topic, t_us, msgspec.convert(obj, SCHEMAS[topic]))
        assert log.complete
    reason = getattr(first_events[-1], "reason", None)
    assert reason is not None
    assert walk_problems(reason, first_events[-1].t, obs, s) == []
    assert rule_problems(SCENARIOS, rules_seen(first_events)) == []
    (world,) = obs.of(WORLD)
    assert s.world is not None
    assert world.walls == [[w.x1, w.y1, w.x2, w.y2] for w in s.world.walls]
    assert verify_log(first_log).ok


def test_a_walk_that_does_not_escape_or_follows_other_rules_is_caught(
    first_events: list[Event],
) -> None:
    s = load_text(example(SCENARIOS), EXAMPLE)
    short = dataclasses.replace(s, duration_us=5 * US)
    reason, _events, obs = run_in_memory(short)
    assert walk_problems(reason, 5 * US, obs, s) == [
        "ended with duration, not exit",
        "ended at 5.0 s, not about 77 s",
    ]
    planted = SCENARIOS.replace("5. **e3**, **e3**:", "5. **e3**:")
    assert rule_problems(planted, rules_seen(first_events)) != []


def test_the_example_with_every_table_warns_of_the_crossing_person() -> None:
    (text,) = blocks(section(SCENARIOS, "## An example with every optional table"), "toml")
    s = load_text(text, "crossing-2.toml")
    reason, events, obs = run_in_memory(s)
    sent = messages(events, wiring.ROBOT)
    warnings = [(t, d) for t, src, dst, d in sent if (src, dst) == ("MF", "WALW")]
    assert [d[0] for _t, d in warnings] == [1]  # <1 ssf>: a moving obstacle found
    assert 10 * US < warnings[0][0] < 12 * US  # "at about 11 s"
    after = [d for t, src, dst, d in sent if (src, dst) == ("WALW", "LEG") and t >= warnings[0][0]]
    assert after[0] == bytes([p.L_STOP])  # e2: quits walking
    assert not [m for m in obs.of(MOTION) if m.command == "contact"]
    assert reason == "duration"


def test_the_python_snippets_run(
    first_log: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    generator, reader = blocks(SCENARIOS, "python")
    monkeypatch.chdir(tmp_path)
    exec(compile(generator, "scenarios.md", "exec"), {})
    reason, _events, obs = run_in_memory(load_file("random-6x4.toml"))
    assert reason == "exit" and not [m for m in obs.of(MOTION) if m.command == "contact"]
    monkeypatch.chdir(first_log.parents[1])
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(reader, "scenarios.md", "exec"), {})
    lines = out.getvalue().splitlines()
    assert len(lines) > 100 and all(len(x.split()) == 4 for x in lines)


# -- the programs page -------------------------------------------------------------------


def test_the_process_tables_match_the_wiring() -> None:
    assert process_table_problems(PROGRAMS) == []
    planted = PROGRAMS.replace("| `MF` | brain | 3 | 40 |", "| `MF` | brain | 3 | 41 |")
    (problem,) = process_table_problems(planted)
    assert problem.startswith("MF: the page says ('brain', 3, 41")
    planted = PROGRAMS.replace("| `FLW`, `MF` |", "| `FLW` |")
    assert process_table_problems(planted)[0].startswith("WALW: the page says")


def test_the_parameter_tables_match_the_programs() -> None:
    assert param_problems(PROGRAMS) == []
    planted = PROGRAMS.replace("| `FLW` | `tol_cm` | 4 |", "| `FLW` | `tol_cm` | 5 |")
    assert param_problems(planted) == ["FLW.tol_cm: default 4, the page says 5"]
    planted = re.sub(r"^\| `CD` \| `radius_cm` .*\n", "", PROGRAMS, flags=re.M)
    assert param_problems(planted) == ["CD.radius_cm: not on the page"]
    planted = PROGRAMS.replace(
        "| `SONAR` | `max_range_m` | 4.0 | m | `[sonar] max_range_m` |",
        "| `SONAR` | `max_range_m` | 4.0 | m | |",
    )
    assert param_problems(planted) == ["SONAR.max_range_m: taken from the scenario"]
    planted = PROGRAMS.replace(
        "| `FLW` | `beam_deg` | 10 | degrees | `[sonar] half_width_deg` |",
        "| `FLW` | `beam_deg` | 10 | degrees | not taken from `[sonar]` |",
    )
    assert param_problems(planted) == ["FLW.beam_deg: taken from the scenario"]


def test_flws_output_table_lists_what_flw_sends_even_when_stopped_in_a_curve() -> None:
    sent = flw_stopped_in_a_curve()
    assert ("CD", b"\x01") in sent  # FLW stops its child CD
    assert output_problems(PROGRAMS, "## FLW: follow left walls", sent) == []
    planted = re.sub(r"^\| `<1>` \| CD \|.*\n", "", PROGRAMS, flags=re.M)
    assert output_problems(planted, "## FLW: follow left walls", sent) == [
        "not on the page: <1> to CD"
    ]


def test_the_programs_page_has_a_row_for_every_rule() -> None:
    assert rule_row_problems(PROGRAMS) == []
    planted = re.sub(r"^\| e4 \|.*\n", "", PROGRAMS, flags=re.M)
    assert rule_row_problems(planted) == ["e4"]


def test_the_quotes_on_the_programs_page_are_the_papers(paper_text: str) -> None:
    assert len(quotes(PROGRAMS)) > 50
    assert quote_problems(PROGRAMS, paper_text) == []
    planted = PROGRAMS.replace("go another 100cm, turn left", "go another 200cm, turn left")
    assert len(quote_problems(planted, paper_text)) == 1
