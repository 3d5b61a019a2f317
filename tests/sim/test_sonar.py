"""The range finder: beam, maximum range, seeded noise and the round trip of sound."""

from __future__ import annotations

import random

from yamabico.sim.geometry import Segment
from yamabico.sim.locomotion import Pose
from yamabico.sim.sonar import TRANSDUCERS, SonarModel, measure, round_trip_us
from yamabico.sim.world import World

WORLD = World((Segment(0, 1, 10, 1), Segment(0, -3, 10, -3)))
LEFT, FRONT, RIGHT, _REAR = TRANSDUCERS


def test_side_transducers_measure_from_the_rim() -> None:
    model = SonarModel(noise_sd=0.0)
    r = measure(WORLD, Pose(5, 0, 0), 0, LEFT, model, random.Random(0))
    assert r.range is not None and abs(r.range - 0.8) < 1e-9  # 1 m minus the 0.2 m rim
    assert r.echo_us == round_trip_us(0.8)


def test_no_echo_beyond_max_range() -> None:
    model = SonarModel(noise_sd=0.0, max_range=2.0)
    r = measure(WORLD, Pose(5, 0, 0), 0, RIGHT, model, random.Random(0))
    assert r.range is None and r.echo_us == model.listen_us()
    assert measure(WORLD, Pose(5, 0, 0), 0, FRONT, model, random.Random(0)).range is None


def test_noise_comes_from_the_runs_rng_and_repeats_with_its_seed() -> None:
    model = SonarModel(noise_sd=0.01)
    a = [measure(WORLD, Pose(5, 0, 0), 0, LEFT, model, random.Random(7)).range for _ in range(3)]
    b = [measure(WORLD, Pose(5, 0, 0), 0, LEFT, model, random.Random(7)).range for _ in range(3)]
    c = measure(WORLD, Pose(5, 0, 0), 0, LEFT, model, random.Random(8)).range
    assert a == b and a[0] != c


def test_round_trip_of_sound() -> None:
    assert round_trip_us(3.43) == 20_000
