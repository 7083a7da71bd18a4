"""The simulated inclinometer: true attitude at rest, specific-force error under acceleration."""

import math

import numpy as np
import pytest

from sim.terrain_features import Ramp, SideSlope
from sim.tilt_sensor import InclinometerModel, SimInclinometer, specific_force_direction, tilt_of
from sim.vehicle import MotorModel, VehicleSim
from tests.sim.conftest import make_terrain
from vehicle import G, VehicleParams

P = VehicleParams()
QUIET = InclinometerModel(noise_std_deg=0.0)


def _sensor(sim: VehicleSim, model: InclinometerModel = QUIET, seed: int = 0) -> SimInclinometer:
    return SimInclinometer(model, sim.state, np.random.default_rng(seed))


def test_reads_the_true_attitude_at_rest():
    """Standing on a slope it reads the slope's roll and pitch (any tau)."""
    terrain = make_terrain(
        (
            Ramp(start_m=(-3, 0), length_m=8, slope_deg=-10),
            SideSlope(start_m=(-5, 0), length_m=10, slope_deg=8),
        ),
        x=(-2, 4),
    )
    sim = VehicleSim(P, terrain)
    roll, pitch = _sensor(sim).read()
    assert roll == pytest.approx(sim.state.roll_rad, abs=1e-9)
    assert pitch == pytest.approx(sim.state.pitch_rad, abs=1e-9)
    assert math.degrees(pitch) == pytest.approx(10.0, abs=1e-6)  # downhill: nose down


def test_braking_reads_nose_down_by_atan_a_over_g():
    """Braking steadily at a_c on flat ground reads pitch +atan(a_c/g) once the filter settles."""
    sim = VehicleSim(P, make_terrain(x=(-2, 12)), MotorModel(tau_s=0.0))
    sensor = _sensor(sim, InclinometerModel(noise_std_deg=0.0, tau_s=0.05))
    sensor.update(sim.advance(0.86, 0.0, 100))
    sensor.update(sim.advance(0.0, 0.0, 45))  # 0.45 s of braking at 1.5 m/s^2, still moving
    assert sim.state.a_mps2 == pytest.approx(-P.a_c_mps2)
    _, pitch = sensor.read()
    assert math.degrees(pitch) == pytest.approx(math.degrees(math.atan(1.5 / G)), abs=0.05)


def test_left_turn_reads_left_side_up():
    """A steady left turn reads positive roll of atan(v*omega/g)."""
    sim = VehicleSim(P, make_terrain(x=(-5, 5), y=(-5, 5)), MotorModel(tau_s=0.0))
    sensor = _sensor(sim, InclinometerModel(noise_std_deg=0.0, tau_s=0.05))
    sensor.update(sim.advance(0.5, 1.0, 300))
    roll, _ = sensor.read()
    assert math.degrees(roll) == pytest.approx(math.degrees(math.atan(0.5 / G)), abs=0.05)


def test_low_pass_time_constant():
    """After a step in specific force the reading covers 1 - 1/e of the step in one tau."""
    tau = 0.3
    sim = VehicleSim(P, make_terrain(x=(-2, 12)), MotorModel(tau_s=0.0))
    sensor = _sensor(sim, InclinometerModel(noise_std_deg=0.0, tau_s=tau))
    sensor.update(sim.advance(0.86, 0.0, 60))  # accelerating for 0.57 s, then constant speed
    sensor.update(sim.advance(0.86, 0.0, 300))
    assert sensor.read()[1] == pytest.approx(0.0, abs=2e-5)  # decayed by e^-10
    sim2 = VehicleSim(P, make_terrain(x=(-2, 12)), MotorModel(tau_s=0.0, accel_limit_mps2=0.5))
    s2 = _sensor(sim2, InclinometerModel(noise_std_deg=0.0, tau_s=tau))
    s2.update(sim2.advance(0.86, 0.0, 30))  # 0.3 s = tau of accelerating at 0.5 m/s^2
    full = -math.atan(0.5 / G)  # accelerating reads nose up
    assert s2.read()[1] / full == pytest.approx(1 - math.exp(-1), abs=0.02)


def test_accel_error_off_and_bias_and_noise():
    """Without the acceleration error it reads the truth; bias shifts it; noise has the set std."""
    sim = VehicleSim(P, make_terrain(x=(-2, 12)), MotorModel(tau_s=0.0))
    ideal = _sensor(sim, InclinometerModel(noise_std_deg=0.0, accel_error=False))
    biased = _sensor(sim, InclinometerModel(noise_std_deg=0.0, bias_roll_deg=1.0))
    noisy = _sensor(sim, InclinometerModel(noise_std_deg=0.5), seed=3)
    ideal.update(sim.advance(0.86, 0.0, 20))
    assert ideal.read()[1] == pytest.approx(0.0, abs=1e-12)
    assert math.degrees(biased.read()[0]) == pytest.approx(1.0)
    reads = np.degrees([noisy.read()[0] for _ in range(4000)])
    assert reads.std() == pytest.approx(0.5, rel=0.05)


def test_direction_model_matches_the_documented_formula():
    """specific_force_direction and tilt_of invert each other at zero acceleration."""
    roll, pitch = np.array([0.2]), np.array([-0.3])
    u = specific_force_direction(roll, pitch, np.zeros(1), np.zeros(1))[0]
    assert tilt_of(u) == pytest.approx((0.2, -0.3))
