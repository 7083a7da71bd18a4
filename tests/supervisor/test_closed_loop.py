"""Closed loop on a 1-D track: the full supervisor stops short of no-go terrain that `none` and
`paper` drive onto, with one cycle of command latency and an a_c-limited drive."""

import math

import pytest

from rcs.supervisor import Intent, Measured, Mode, Supervisor
from vehicle import VehicleParams
from vehicle.prediction import TerrainPrediction, TerrainSample, TerrainStatus

P = VehicleParams()
T_S = 0.1
HAZARD_X = 2.0  # from here the vehicle would rest at roll 35 deg: statically unstable (C1)
SENSOR_RANGE = 1.3


def attitude(x: float, end: float = math.inf) -> tuple[float, float]:
    return (math.radians(35.0), 0.0) if HAZARD_X <= x < end else (0.0, 0.0)


def predict(x: float, end: float = math.inf) -> TerrainPrediction:
    """What a good terrain model reports at x: samples every 0.18 m up to the sensor range, the
    first no-go one placed where the no-go terrain begins (the supervisor stops stop_margin_m
    before a no-go sample's distance, so the model must not report it late)."""
    samples: list[TerrainSample] = []
    for k in range(1, 8):
        d = 0.18 * k
        roll, pitch = attitude(x + d, end)
        if roll and not any(s.roll_rad for s in samples):
            d = max(0.0, HAZARD_X - x)
        samples.append(TerrainSample(d, roll, pitch))
    return TerrainPrediction(TerrainStatus.OK, tuple(samples), unknown_distance_m=SENSOR_RANGE)


def drive(mode: Mode, end: float = math.inf, seconds: float = 8.0) -> tuple[bool, float, float]:
    """Run the loop; return (ever on the hazard, farthest centre position, final speed)."""
    sup = Supervisor(mode, P)
    x, v, pending = 0.0, 0.0, 0.0
    farthest, on_hazard = 0.0, False
    for k in range(int(seconds / T_S)):
        roll, pitch = attitude(x, end)
        on_hazard = on_hazard or bool(roll)
        state = Measured(v_mps=v, roll_rad=roll, pitch_rad=pitch, terrain_age_s=0.03)
        d = sup.step(k * T_S, Intent(P.v_max_mps, 0.0), predict(x, end), state)
        # the command computed now takes effect next cycle; the drive follows it at <= a_c
        target, pending = pending, d.v_mps
        dv = max(-P.a_c_mps2 * T_S, min(P.a_c_mps2 * T_S, target - v))
        x += (v + 0.5 * dv) * T_S
        v += dv
        farthest = max(farthest, x)
    return on_hazard, farthest, v


@pytest.mark.parametrize("end", [math.inf, HAZARD_X + 0.15], ids=["wide", "narrow"])
def test_full_stops_before_the_hazard(end):
    """full: the vehicle comes to rest short of the no-go terrain (wide or only 0.15 m long)."""
    on_hazard, farthest, v = drive(Mode.FULL, end)
    assert not on_hazard and farthest < HAZARD_X - 0.05
    assert farthest > HAZARD_X - 0.4  # it drove up to the hazard, it did not stop at the start
    assert v == pytest.approx(0.0, abs=1e-9)


def test_paper_stops_for_a_wide_hazard_but_not_a_narrow_one():
    """paper: the D_tr sample stops it before a wide no-go strip, but a strip shorter than the
    stopping distance leaves the D_tr sample before the stop completes and it speeds up onto it."""
    assert not drive(Mode.PAPER)[0]
    assert drive(Mode.PAPER, HAZARD_X + 0.15)[0]


@pytest.mark.parametrize("mode", [Mode.NONE, Mode.INCLINOMETER])
def test_blind_modes_drive_onto_it(mode):
    """none ignores terrain and inclinometer only notices once it is on it."""
    assert drive(mode)[0]
