"""scenarios/props/walw.props: the built-in scenarios pass it, and each property fails
on the paper's programs with a planted bug (tests/props/planted.py)."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.props.planted import run, tampered
from yamabico.kernel import SVC, Compute, Context, Message, Send
from yamabico.programs import cd, flw, mf, walw
from yamabico.props import check, load
from yamabico.sim.builtins import names, text

WALW_PROPS = Path(__file__).parents[2] / "scenarios" / "props" / "walw.props"
BRAIN_WALW = ("brain", 1)
LATE_US = 600_000  # past the 500 ms deadlines


def one(name: str) -> list[object]:
    return [p for p in load(WALW_PROPS) if p.name == name]


def test_the_file_has_the_paper_properties_each_citing_its_source() -> None:
    props = load(WALW_PROPS)
    assert len(props) >= 6
    uncited = [p.name for p in props if '"' not in p.description]
    assert not uncited


@pytest.mark.parametrize("scenario", [n for n in names() if n != "maze"])
def test_builtin_scenarios_pass(monkeypatch: pytest.MonkeyPatch, scenario: str) -> None:
    report = run(monkeypatch, scenario, WALW_PROPS)
    assert report.ok, [str(v) for r in report.results for v in r.violations[:1]]


def _to_parent(ctx: Context, svc: SVC) -> bool:
    return isinstance(svc, Send) and svc.dst not in ctx.servers


def _sends(svc: SVC, data: bytes, dst: object) -> bool:
    """``svc`` sends a message starting with ``data`` to ``dst``."""
    return isinstance(svc, Send) and svc.data.startswith(data) and svc.dst == dst


def test_cd_that_answers_late_fails_cd_answers(monkeypatch: pytest.MonkeyPatch) -> None:
    def late(ctx: Context, svc: SVC) -> list[SVC]:
        return [Compute(LATE_US), svc] if _to_parent(ctx, svc) else [svc]

    prop = one("cd-answers")
    assert run(monkeypatch, "l-corner", prop, duration_s=30).ok
    report = run(monkeypatch, "l-corner", prop, bugs={"CD": tampered(cd, late)}, duration_s=30)
    (result,) = report.results
    w = result.violations[0]
    assert not result.ok and w.deadline == w.t + 500_000 and w.bound[0][0] == "R"


def test_flw_that_answers_stop_late_fails_flw_answers_stop(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    def late(ctx: Context, svc: SVC) -> list[SVC]:
        return [Compute(LATE_US), svc] if _sends(svc, b"\x03", BRAIN_WALW) else [svc]

    prop = one("flw-answers-stop")
    assert not run(monkeypatch, "l-corner", prop, bugs={"FLW": tampered(flw, late)}).ok


def test_walw_that_starts_flw_twice_fails_the_alternation(monkeypatch: pytest.MonkeyPatch) -> None:
    def twice(ctx: Context, svc: SVC) -> list[SVC]:
        start_flw = _sends(svc, b"\x00", ctx.children[0]) and len(svc.data) == 1  # type: ignore[union-attr]
        return [svc, svc] if start_flw else [svc]

    prop = one("flw-start-stop-alternate")
    report = run(monkeypatch, "corridor", prop, bugs={"WALW": tampered(walw, twice)}, duration_s=10)
    assert not report.ok


def test_mf_that_warns_before_it_is_started_fails(monkeypatch: pytest.MonkeyPatch) -> None:
    said: list[int] = []

    def early(ctx: Context, svc: SVC) -> list[SVC]:
        if said:
            return [svc]
        said.append(1)
        return [Send(BRAIN_WALW, b"\x00\x00\x0a"), svc]

    prop = one("mf-quiet-before-start")
    report = run(monkeypatch, "corridor", prop, bugs={"MF": tampered(mf, early)}, duration_s=5)
    assert not report.ok


def test_mf_that_warns_after_it_is_stopped_fails(monkeypatch: pytest.MonkeyPatch) -> None:
    def after_stop(ctx: Context, svc: SVC) -> list[SVC]:
        stop_sonar = isinstance(svc, Send) and svc.data == b"\x01"
        return [svc, Send(BRAIN_WALW, b"\x00\x00\x14")] if stop_sonar else [svc]

    prop = one("mf-quiet-while-stopped")
    assert run(monkeypatch, "stop", prop).results[0].verdict == "pass"
    assert not run(monkeypatch, "stop", prop, bugs={"MF": tampered(mf, after_stop)}).ok


def test_mf_that_warns_twice_fails_one_warning_per_start(monkeypatch: pytest.MonkeyPatch) -> None:
    def twice(ctx: Context, svc: SVC) -> list[SVC]:
        return [svc, svc] if _to_parent(ctx, svc) else [svc]

    prop = one("mf-one-warning-per-start")
    assert run(monkeypatch, "crossing", prop).results[0].verdict == "pass"
    assert not run(monkeypatch, "crossing", prop, bugs={"MF": tampered(mf, twice)}).ok


def test_mf_that_warns_too_far_fails_the_warning_distance(monkeypatch: pytest.MonkeyPatch) -> None:
    def far(ctx: Context, svc: SVC) -> list[SVC]:
        if isinstance(svc, Send) and _to_parent(ctx, svc):
            return [Send(BRAIN_WALW, svc.data[:1] + b"\x00\x2d")]  # 45 cm
        return [svc]

    prop = one("mf-warning-distance")
    assert not run(monkeypatch, "crossing", prop, bugs={"MF": tampered(mf, far)}).ok


def test_walw_blind_to_walls_ahead_touches_the_wall(monkeypatch: pytest.MonkeyPatch) -> None:
    def blind(ctx: Context, msg: Message) -> bool:
        # SONAR's front watch (e4, e5) and MF's warnings (e2) never reach it
        watch = msg.sender == ctx.servers[0] and msg.key == 2
        return not watch and msg.sender != ctx.children[1]

    props = one("no-wall-contact") + one("clearance-5cm")
    assert run(monkeypatch, "dead-end", props, duration_s=60).ok
    report = run(
        monkeypatch, "dead-end", props, bugs={"WALW": tampered(walw, on_message=blind)},
        duration_s=60,
    )  # fmt: skip
    assert report.failed == ["no-wall-contact", "clearance-5cm"]


def test_walw_that_never_starts_does_not_reach_the_exit(monkeypatch: pytest.MonkeyPatch) -> None:
    def deaf(ctx: Context, msg: Message) -> bool:
        return not msg.from_rcs

    prop = one("reaches-exit")
    assert run(monkeypatch, "corridor", prop).results[0].verdict == "pass"
    report = run(monkeypatch, "corridor", prop, bugs={"WALW": tampered(walw, on_message=deaf)})
    assert not report.ok


#: The corridor, with job commands <0> start and <2 100> designate cycle time to WALW.
CYCLE = text("corridor") + "".join(
    f'\n[[jobs]]\nt_s = 0\nprocess = "WALW"\ndata = "{data}"\n' for data in ("00", "020064")
)


def test_walw_forwards_the_cycle_time_or_fails(monkeypatch: pytest.MonkeyPatch) -> None:
    def wrong(ctx: Context, svc: SVC) -> list[SVC]:
        if _sends(svc, b"\x03", ctx.children[0]):
            return [Send(ctx.children[0], b"\x03\x00\x65")]  # t + 1
        return [svc]

    prop = one("walw-forwards-cycle-time")
    assert run(monkeypatch, CYCLE, prop, duration_s=5).results[0].verdict == "pass"
    assert not run(monkeypatch, CYCLE, prop, bugs={"WALW": tampered(walw, wrong)}, duration_s=5).ok


def test_the_recorded_maze_passes(tmp_path: Path) -> None:
    from yamabico.sim.builtins import resolve
    from yamabico.sim.recording import record

    log = tmp_path / "maze.mcap"
    record(resolve("maze"), 0, log)
    report = check(log, WALW_PROPS)
    assert report.ok and report.complete
    assert report.result("reaches-exit").verdict == "pass"
