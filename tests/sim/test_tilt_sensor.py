"""The simulated inclinometer: true attitude at rest, specific-force error under acceleration."""

import math

import numpy as np
import pytest

from sim.terrain_features import Ramp, SideSlope
from sim.tilt_sensor import InclinometerModel, SimInclinometer
from sim.vehicle import MotorModel, VehicleSim
from tests.sim.conftest import make_terrain
from vehicle import G, VehicleParams
from vehicle.inclinometer import AccelerationErrorFilter, AttitudeCompensator, apparent_attitude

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


def test_steady_reading_is_the_shared_apparent_attitude():
    """Accelerating steadily along a side slope, the settled reading is vehicle.inclinometer's
    apparent attitude of the true state: the simulator uses the shared model."""
    terrain = make_terrain((SideSlope(start_m=(-5, 0), length_m=10, slope_deg=8),), x=(-2, 6))
    sim = VehicleSim(P, terrain, MotorModel(tau_s=0.0, accel_limit_mps2=0.5))
    sensor = _sensor(sim, InclinometerModel(noise_std_deg=0.0, tau_s=0.05))
    sensor.update(sim.advance(0.86, 0.0, 100))  # 1 s at 0.5 m/s^2: 20 tau
    s = sim.state
    assert s.a_mps2 == pytest.approx(0.5) and abs(s.roll_rad) > math.radians(7)
    want = apparent_attitude(s.roll_rad, s.pitch_rad, s.a_mps2, s.vw_mps2)
    assert sensor.read() == pytest.approx(want, abs=1e-8)
    assert abs(want[1] - s.pitch_rad) > math.radians(2)  # the load is really there


def test_reading_is_true_attitude_plus_the_shared_filtered_error():
    """Step by step the reading is the true attitude plus the error of
    vehicle.inclinometer.AccelerationErrorFilter (attitude changes are not lagged)."""
    terrain = make_terrain(
        (
            Ramp(start_m=(0.5, 0), length_m=3, slope_deg=12),
            SideSlope(start_m=(1.5, 0), length_m=3, slope_deg=6),
        ),
        x=(-2, 8),
    )
    sim = VehicleSim(P, terrain, MotorModel(tau_s=0.05))
    sensor = _sensor(sim, InclinometerModel(noise_std_deg=0.0, tau_s=0.4))
    ref = AccelerationErrorFilter(0.4)
    ref.error = (0.0, 0.0)
    for k in range(30):
        traj = sim.advance(0.86 if k < 20 else 0.0, 0.6 if k % 10 < 5 else -0.6, 10)
        sensor.update(traj)
        for i in range(len(traj)):
            st = traj.state(i)
            e_raw = apparent_attitude(st.roll_rad, st.pitch_rad, st.a_mps2, st.vw_mps2)
            ref.step(traj.step_s, (e_raw[0] - st.roll_rad, e_raw[1] - st.pitch_rad))
        s = sim.state
        assert ref.error is not None
        want = (s.roll_rad + ref.error[0], s.pitch_rad + ref.error[1])
        assert sensor.read() == pytest.approx(want, abs=1e-12)


def test_compensator_inverts_the_simulated_sensor():
    """Fed the sim's per-step accelerations, vehicle.inclinometer.AttitudeCompensator recovers
    the true attitude from the simulated readings to rounding: model and inverse agree."""
    terrain = make_terrain((Ramp(start_m=(0.5, 0), length_m=3, slope_deg=10),), x=(-2, 8))
    sim = VehicleSim(P, terrain, MotorModel(tau_s=0.05))
    sensor = _sensor(sim, InclinometerModel(noise_std_deg=0.0, tau_s=0.3))
    comp = AttitudeCompensator(0.3)
    s = sim.state
    assert comp.compensate(0.0, *sensor.read(), s.a_mps2, s.vw_mps2) == pytest.approx(
        (s.roll_rad, s.pitch_rad), abs=1e-12
    )
    worst_raw = worst = 0.0
    for k in range(300):  # 3 s: accelerate, weave, brake, one 10 ms step per reading
        v, w = (0.86, 0.9 if (k // 40) % 2 else -0.9) if k < 200 else (0.0, 0.0)
        traj = sim.advance(v, w, 1)
        sensor.update(traj)
        s = sim.state
        reading = sensor.read()
        roll, pitch = comp.compensate(traj.step_s, *reading, s.a_mps2, s.vw_mps2)
        worst_raw = max(worst_raw, abs(reading[0] - s.roll_rad), abs(reading[1] - s.pitch_rad))
        worst = max(worst, abs(roll - s.roll_rad), abs(pitch - s.pitch_rad))
    assert math.degrees(worst_raw) > 2.0
    assert worst < 1e-9
