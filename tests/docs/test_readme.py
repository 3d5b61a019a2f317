"""The README's examples run as they are written."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

from yamabico.trace.events import RunEnd
from yamabico.trace.reader import open_log

README = Path(__file__).resolve().parents[2] / "README.md"


def python_blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", README.read_text(encoding="utf-8"), flags=re.S)


def test_the_readme_ping_pong_example_runs_as_pasted(tmp_path: Path) -> None:
    (block,) = [b for b in python_blocks() if "def ping" in b]
    script = tmp_path / "pingpong.py"
    script.write_text(block, encoding="utf-8")
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, check=True)
    reason, count, *_ = out.stdout.split()
    assert reason == "duration" and int(count) > 50


def test_the_quick_start_block_has_exactly_two_lines() -> None:
    text = README.read_text(encoding="utf-8")
    section = text.split("## Quick start", 1)[1]
    block = section.split("```", 2)[1].split("\n", 1)[1]
    lines = [line for line in block.splitlines() if line.strip()]
    assert len(lines) == 2
    assert "yamabico record" in lines[0] and "pytest" in lines[1]


def test_the_readme_maze_is_escaped_by_walw(tmp_path: Path) -> None:
    text = README.read_text(encoding="utf-8")
    (block,) = re.findall(r"```toml\n(.*?)```", text, flags=re.S)
    scenario = tmp_path / "my-maze.toml"
    scenario.write_text(block, encoding="utf-8")
    out = tmp_path / "my-maze.mcap"
    subprocess.run(
        [sys.executable, "-m", "yamabico", "record", str(scenario), "-o", str(out), "--quiet"],
        capture_output=True,
        text=True,
        check=True,
    )
    with open_log(out) as log:
        events = list(log.events())
    assert isinstance(events[-1], RunEnd) and events[-1].reason == "exit"
