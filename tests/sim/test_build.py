"""The wiring hands each process the parameters that follow from the scenario."""

from __future__ import annotations

from tests.sim.helpers import Result, run_scenario
from yamabico.programs import protocol as p
from yamabico.sim import builtins
from yamabico.sim.build import build
from yamabico.sim.scenario import load_text


def l_corner(radius_m: float = 0.2, half_width_deg: float = 10.0) -> str:
    """The l-corner built-in with another robot radius and sonar beam."""
    text = builtins.text("l-corner").replace(
        "start = [2.0, 1.1, 0]", f"start = [2.0, 1.1, 0]\nradius_m = {radius_m}"
    )
    return text + f"\n[sonar]\nhalf_width_deg = {half_width_deg}\n"


def test_flw_gets_the_beam_and_the_mount_of_the_scenario() -> None:
    run = build(load_text(l_corner(radius_m=0.25, half_width_deg=15), "x.toml"))
    params = run.machine.process(run.addresses["FLW"]).ctx.params
    assert params["beam_deg"] == 15 and params["mount_cm"] == 25
    walw = run.machine.process(run.addresses["WALW"]).ctx.params
    assert walw["mount_cm"] == params["mount_cm"]


def test_what_a_scenario_writes_in_flw_params_wins() -> None:
    text = l_corner(half_width_deg=15) + "[processes.FLW]\nparams = { beam_deg = 12 }\n"
    run = build(load_text(text, "x.toml"))
    assert run.machine.process(run.addresses["FLW"]).ctx.params["beam_deg"] == 12


def corner(result: Result) -> tuple[int, float]:
    """FLW's ``back`` [cm] and the robot's x [m] where WALW turns left (e3)."""
    t_gone, data = next(
        (t, d) for t, _s, _d, d in result.messages("FLW", "WALW") if d[:1] == b"\x01"
    )
    turn = [t for t, _s, _d, d in result.messages("WALW", "LEG") if t >= t_gone][1]
    return p.get_u16(data, 1), result.pose_at(turn + 1).x


def test_a_wider_beam_is_counted_in_back_so_e3_still_turns_mid_corridor() -> None:
    """A 20 degree beam hears the wall's end longer: FLW must say the wall ended farther back."""
    back_10, x_10 = corner(run_scenario(load_text(l_corner(), "x.toml")))
    wide = run_scenario(load_text(l_corner(half_width_deg=20), "x.toml"))
    back_20, x_20 = corner(wide)
    assert back_20 >= back_10 + 10
    assert abs(x_10 - 7.0) < 0.2 and abs(x_20 - 7.0) < 0.2  # the middle of the crossing corridor
    assert wide.reason == "exit" and wide.min_clearance() > 0.75


def test_flw_told_the_old_beam_turns_late() -> None:
    """Planted fault: the 20 degree beam, with FLW told it is 10 degrees wide."""
    text = l_corner(half_width_deg=20) + "[processes.FLW]\nparams = { beam_deg = 10 }\n"
    _back, x = corner(run_scenario(load_text(text, "x.toml")))
    assert abs(x - 7.0) >= 0.2
