"""The WALW property set (scenarios/props/walw.props) over a 1M-event log, against Reelay.

The log is the paper's robot walking round a ring corridor (bench/ring.toml,
5050 simulated seconds, just over 1M kernel events plus the /sim/* samples),
recorded once into ``--dir``. Side by side, on the same records in memory:

* ``props``: :class:`yamabico.props.PropsChecker` with the eleven properties:
  field derivation (names, decoded arguments, clearance), predicates, monitors,
  deadlines, witnesses;
* ``reelay``: Reelay (its Python bindings), one monitor per property in past-time
  MTL: ``dense_timed_monitor`` for the three with deadlines, ``discrete_timed_monitor``
  (one step per update, with ``pre``) for the eight about the order of events.
  Reelay's timed monitors bind no data, so each property becomes its propositional
  form (an alias's ``dst = @R.src`` is dropped: the one FLW and the one CD of the
  robot make them the same), and its atoms
  (``req``, ``ans``, ...) are computed in Python from the same derived fields.
  Each monitor is fed only the records of its property's topics, as our dispatcher
  does; records of the same microsecond are one update (their atoms or-ed), since
  a dense-time monitor reads a zero-length segment as a glitch. Two figures: the
  monitors' updates alone (atoms computed beforehand, untimed: the most favourable
  to Reelay) and atoms plus updates.

Then the cost of properties in ``yamabico verify``: the 15 invariants alone
(``verify_log``) against the invariants and the property set in the same read
(``yamabico verify --props``). Goals: ``props`` at least 2x Reelay's events per
second; the properties add at most 50 % to the audit's time. CPU time
(``time.process_time``) and wall time, the best of ``--repeat``, the two contenders of
each comparison run in turn (a, b, a, b, ...).

    python bench/bench_props.py [--dir DIR] [--repeat 3]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import reelay  # type: ignore[import-untyped]

from yamabico.cli.propcheck import audit
from yamabico.props import PropsChecker, load
from yamabico.props.topics import Context
from yamabico.sim.recording import record
from yamabico.sim.scenario import load_text
from yamabico.trace.events import Event
from yamabico.trace.reader import open_log
from yamabico.verify import verify_log

ROOT = Path(__file__).resolve().parents[1]
RING = Path(__file__).with_name("ring.toml")
WALW_PROPS = ROOT / "scenarios" / "props" / "walw.props"

Rec = dict[str, Any]
Atom = Callable[[str, Rec], bool]


def _msg(src: str | None = None, dst: str | None = None, key: int | None = None) -> Atom:
    def atom(topic: str, r: Rec) -> bool:
        return (
            topic == "msg_send"
            and (src is None or r["src_name"] == src)
            and (dst is None or r["dst_name"] == dst)
            and (key is None or r["key"] == key)
        )

    return atom


def _recv(dst: str, key: int, not_from: tuple[str, ...] = ()) -> Atom:
    def atom(t: str, r: Rec) -> bool:
        return (
            t == "msg_receive"
            and r.get("dst_name") == dst
            and r.get("key") == key
            and r.get("src_name") not in not_from
        )

    return atom


def _mf_warn(t: str, r: Rec) -> bool:
    return t == "msg_send" and r["src_name"] == "MF" and r["dst_name"] != "SONAR"


DENSE, DISCRETE = "dense", "discrete"

#: name -> (monitor, past-time MTL formula, atoms); an output segment false is a
#: violation. The properties with deadlines need the dense-time monitor; the others
#: are about the order of events, which the discrete monitor (one step per update,
#: with ``pre``) states exactly.
REELAY: dict[str, tuple[str, str, dict[str, Atom]]] = {
    "cd-answers": (
        DENSE,
        "not((not {ans}) since[500001:] {req})",
        {
            "req": _msg(dst="CD", key=0),
            "ans": lambda t, r: _msg(src="CD")(t, r) or _msg("WALW", "LEG", 1)(t, r),
        },
    ),
    "flw-answers-stop": (
        DENSE,
        "not((not {ans}) since[500001:] {req})",
        {"req": _msg("WALW", "FLW", 1), "ans": _msg("FLW", "WALW", 3)},
    ),
    "flw-start-stop-alternate": (
        DISCRETE,
        "not({start} and pre((not {stop}) since {start}))",
        {"start": _msg("WALW", "FLW", 0), "stop": _msg("WALW", "FLW", 1)},
    ),
    "mf-quiet-before-start": (
        DISCRETE,
        "not({send} and not(once {start}))",
        {"send": _msg(src="MF"), "start": _recv("MF", 0)},
    ),
    "mf-quiet-while-stopped": (
        DISCRETE,
        "not({warn} and ((not {start}) since {stop}))",
        {"warn": _mf_warn, "start": _recv("MF", 0), "stop": _recv("MF", 1)},
    ),
    "mf-one-warning-per-start": (
        DISCRETE,
        "not({warn} and pre((not {start}) since {warn}))",
        {"warn": _mf_warn, "start": _recv("MF", 0)},
    ),
    "mf-warning-distance": (
        DISCRETE,
        "not {far}",
        {"far": lambda t, r: _mf_warn(t, r) and not r["args"].get("ssf", 0) < 30},
    ),
    "no-wall-contact": (
        DISCRETE,
        "not {contact}",
        {"contact": lambda t, r: t == "/sim/motion" and r.get("command") == "contact"},
    ),
    "clearance-5cm": (
        DISCRETE,
        "not {close}",
        {"close": lambda t, r: t == "/sim/pose" and r.get("clearance", 1.0) < 0.05},
    ),
    "reaches-exit": (
        DISCRETE,
        "(not(once {world})) or (once {inside})",
        {
            "world": lambda t, r: t == "/sim/world" and bool(r.get("has_exit")),
            "inside": lambda t, r: t == "/sim/pose" and bool(r.get("in_exit")),
        },
    ),
    "walw-forwards-cycle-time": (
        DENSE,
        "not((not {fwd}) since[10001:] {cyc})",
        {"cyc": _recv("WALW", 2, ("FLW", "MF", "SONAR", "LEG")), "fwd": _msg("WALW", "FLW", 3)},
    ),
}


def ring_log(folder: Path) -> Path:
    """The 1M-event ring log, recorded once."""
    path = folder / "ring-s0.mcap"
    if not path.exists():
        print(f"recording {path} (about two minutes) ...", flush=True)
        record(load_text(RING.read_text(), str(RING)), 0, path)
    return path


def best(repeat: int, fn: Callable[[], Any]) -> tuple[float, float, Any]:
    """(cpu s, wall s, result) of the fastest of ``repeat`` runs."""
    runs = []
    for _ in range(repeat):
        c0, w0 = time.process_time(), time.perf_counter()
        out = fn()
        runs.append((time.process_time() - c0, time.perf_counter() - w0, out))
    return min(runs, key=lambda r: r[0])


def best_of_pair(
    repeat: int, first: Callable[[], Any], second: Callable[[], Any]
) -> tuple[tuple[float, float, Any], tuple[float, float, Any]]:
    """:func:`best` of two contenders run in turn (a, b, a, b, ...): on a shared machine
    both see the same load."""
    runs: tuple[list[Any], list[Any]] = ([], [])
    for _ in range(repeat):
        for fn, out in ((first, runs[0]), (second, runs[1])):
            c0, w0 = time.process_time(), time.perf_counter()
            res = fn()
            out.append((time.process_time() - c0, time.perf_counter() - w0, res))
    a, b = (min(r, key=lambda x: x[0]) for r in runs)
    return a, b


def reelay_inputs(records: list[Any]) -> dict[str, list[dict[str, Any]]]:
    """Per property, the update dicts of the records of its topics (atoms computed)."""
    ctx = Context(join=True, pose_derived=True)
    out: dict[str, list[dict[str, Any]]] = {name: [] for name in REELAY}
    topics = {
        name: {"/sim/world", "/sim/pose", "/sim/motion"}
        if name in ("no-wall-contact", "clearance-5cm", "reaches-exit")
        else {"msg_send", "msg_receive"}
        for name in REELAY
    }
    for r in records:
        if type(r) is tuple:
            topic, t, obj = r
            rec = ctx.sample(topic, t, obj)
        else:
            ev: Event = r
            topic = ev.__struct_config__.tag
            if topic == "proc":
                ctx.note_proc(ev)  # type: ignore[arg-type]
            if topic not in ("msg_send", "msg_receive"):
                continue
            t = ev.t
            rec = ctx.kernel(ev)
        for name, (_mode, _formula, atoms) in REELAY.items():
            if topic in topics[name]:
                rows = out[name]
                if rows and rows[-1]["time"] == t:
                    # Records at the same microsecond are one instant for a dense-time
                    # monitor (a zero-length segment is a glitch): their atoms are or-ed.
                    row = rows[-1]
                    for atom, test in atoms.items():
                        row[atom] = row[atom] or test(topic, rec)
                else:
                    row = {"time": t}
                    for atom, test in atoms.items():
                        row[atom] = test(topic, rec)
                    rows.append(row)
    return out


def run_reelay(inputs: dict[str, list[dict[str, Any]]]) -> dict[str, int]:
    """Violations (output segments with value false) per property."""
    found: dict[str, int] = {}
    for name, (mode, formula, _atoms) in REELAY.items():
        bad = 0
        if mode == DENSE:
            m = reelay.dense_timed_monitor(pattern=formula)
            for row in inputs[name]:
                for seg in m.update(row):
                    if not seg["value"]:
                        bad += 1
        else:
            d = reelay.discrete_timed_monitor(pattern=formula)
            for row in inputs[name]:
                out = d.update(row)
                if out and not out["value"]:
                    bad += 1
        found[name] = bad
    return found


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--dir", type=Path, default=None, help="Where the log is kept.")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    folder = args.dir or Path(tempfile.mkdtemp(prefix="bench-props-"))
    folder.mkdir(parents=True, exist_ok=True)
    log = ring_log(folder)
    props = load(WALW_PROPS)
    with open_log(log) as reader:
        records = list(reader.records(PropsChecker(props).sim_topics))
    n_events = sum(1 for r in records if type(r) is not tuple)
    n = len(records)
    print(f"{log}: {n_events:,} kernel events, {n - n_events:,} /sim samples")

    def ours() -> Any:
        return PropsChecker(props).report_after(records)

    a_cpu, a_wall, inputs = best(1, lambda: reelay_inputs(records))
    (p_cpu, p_wall, report), (r_cpu, r_wall, found) = best_of_pair(
        args.repeat, ours, lambda: run_reelay(inputs)
    )
    updates = sum(len(v) for v in inputs.values())
    print(f"{'':28} {'cpu s':>8} {'wall s':>8} {'records/s':>12}")
    print(f"{'props (ours)':28} {p_cpu:8.2f} {p_wall:8.2f} {n / p_cpu:12,.0f}")
    print(f"{'reelay, updates only':28} {r_cpu:8.2f} {r_wall:8.2f} {n / r_cpu:12,.0f}")
    rc = r_cpu + a_cpu
    print(f"{'reelay, atoms + updates':28} {rc:8.2f} {r_wall + a_wall:8.2f} {n / rc:12,.0f}")
    print(f"reelay updates: {updates:,} over {len(REELAY)} monitors")
    print(f"ratio props / reelay (updates only): {r_cpu / p_cpu:.2f}x   (goal >= 2x)")
    print(f"ratio props / reelay (atoms + updates): {rc / p_cpu:.2f}x")
    ours_failed = {r.id: r.count for r in report.results if r.count}
    print(f"verdicts: props failed {ours_failed or 'none'}; reelay failed "
          f"{ {k: v for k, v in found.items() if v} or 'none'}")  # fmt: skip

    (v_cpu, v_wall, _), (b_cpu, b_wall, _) = best_of_pair(
        args.repeat, lambda: verify_log(log), lambda: audit(log, props, log_props=False)
    )
    print(f"{'verify (15 invariants)':28} {v_cpu:8.2f} {v_wall:8.2f}")
    print(f"{'verify --props walw.props':28} {b_cpu:8.2f} {b_wall:8.2f}")
    print(f"properties add {100 * (b_cpu / v_cpu - 1):.0f} % cpu, "
          f"{100 * (b_wall / v_wall - 1):.0f} % wall to the audit   (goal <= 50 %)")  # fmt: skip


if __name__ == "__main__":
    main()
