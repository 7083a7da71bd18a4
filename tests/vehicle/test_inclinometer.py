"""The inclinometer model under acceleration (vehicle.inclinometer) and its compensation.

The forward model here is written independently of vehicle.inclinometer: it integrates
the sensor at 1 kHz (the direction of g - a in {B}, its error low-passed with tau) while a
vehicle accelerates, cruises, turns and brakes; the compensator sees only 10 Hz samples of the
indicated attitude, v and omega.
"""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from vehicle.inclinometer import (
    AccelerationErrorFilter,
    AttitudeCompensator,
    acceleration_error,
    apparent_attitude,
    compensate_attitude,
)

G = 9.80665


def test_lateral_load_error_matches_design_figure():
    """At v*omega = 1.35 m/s^2 on level ground the indicated roll is ~7.8 deg, left side up."""
    roll, pitch = apparent_attitude(0.0, 0.0, 0.0, 1.35)
    assert math.degrees(roll) == pytest.approx(7.84, abs=0.02)
    assert pitch == pytest.approx(0.0, abs=1e-12)


def test_braking_error_matches_design_figure():
    """Braking at a_c = 1.5 m/s^2 reads ~8.7 deg nose down (positive pitch)."""
    _, pitch = apparent_attitude(0.0, 0.0, -1.5, 0.0)
    assert math.degrees(pitch) == pytest.approx(8.70, abs=0.02)


def test_no_acceleration_no_error():
    """Standing on a slope, the apparent attitude is the true one."""
    r, p = apparent_attitude(0.2, -0.1, 0.0, 0.0)
    assert r == pytest.approx(0.2) and p == pytest.approx(-0.1)


def _profile(t: float) -> tuple[float, float, float, float]:
    """(v, omega, true roll, true pitch) of a vehicle that accelerates, turns, then brakes."""
    if t < 0.6:
        v = 1.5 * t
    elif t < 3.0:
        v = 0.9
    elif t < 3.6:
        v = 0.9 - 1.5 * (t - 3.0)
    else:
        v = 0.0
    omega = math.radians(60.0) if 1.2 <= t < 2.6 else 0.0
    roll = math.radians(5.0) * math.sin(0.7 * t)  # rolling terrain under it
    pitch = math.radians(8.0) * math.cos(0.5 * t)
    return v, omega, roll, pitch


def _simulate(tau: float, seconds: float = 5.0) -> list[tuple[float, ...]]:
    """1 kHz sensor; returns 10 Hz (t, v, omega, true roll, true pitch, indicated roll, pitch)."""
    dt = 1e-3
    e = np.zeros(2)
    out: list[tuple[float, ...]] = []
    for k in range(int(seconds / dt) + 1):
        t = k * dt
        v, w, roll, pitch = _profile(t)
        v2, *_ = _profile(t + dt)
        a = (v2 - v) / dt
        # specific force in {B}: (a, v*omega, 0) + g * up_B
        up = np.array(
            [-math.sin(pitch), math.sin(roll) * math.cos(pitch), math.cos(roll) * math.cos(pitch)]
        )
        f = np.array([a, v * w, 0.0]) + G * up
        f /= np.linalg.norm(f)
        raw = np.array([math.atan2(f[1], f[2]) - roll, math.asin(-f[0]) - pitch])
        e = raw if tau == 0 else e + (raw - e) * (1 - math.exp(-dt / tau))
        if k % 100 == 0:
            out.append((t, v, w, roll, pitch, roll + float(e[0]), pitch + float(e[1])))
    return out


def _errors(tau: float) -> tuple[np.ndarray, np.ndarray]:
    comp = AttitudeCompensator(tau)
    raw_err, comp_err = [], []
    for t, v, w, roll, pitch, mr, mp in _simulate(tau):
        cr, cp = comp.update(t, mr, mp, v, w)
        if t == 0:
            continue  # the first sample has no v history: nothing to estimate a from
        raw_err.append(max(abs(mr - roll), abs(mp - pitch)))
        comp_err.append(max(abs(cr - roll), abs(cp - pitch)))
    return np.degrees(raw_err), np.degrees(comp_err)


@pytest.mark.parametrize("tau", [0.3, 1.0, 2.0])
def test_compensation_removes_most_of_the_error(tau):
    """With gyro stabilisation, errors of several degrees shrink to under 1 deg compensated
    (the worst just after a step of omega, known only at the cycle rate) and ~0.1 deg typically."""
    raw, comp = _errors(tau)
    assert raw.max() > 2.5
    assert comp.max() < 0.8
    assert comp.max() < raw.max() / 3
    assert float(np.median(comp)) < 0.1


def test_plain_accelerometer_is_compensated_between_acceleration_steps():
    """tau = 0: the error follows a instantly; only samples at a step of a stay wrong."""
    raw, comp = _errors(0.0)
    assert raw.max() > 7.0
    assert float(np.median(comp)) < 0.05
    assert int(np.count_nonzero(comp > 0.5)) <= 5  # the instants where a or omega steps


def test_gap_restarts_and_non_finite_passes_through():
    """A NaN input is returned untouched; a long gap restarts from the steady state."""
    comp = AttitudeCompensator(1.0)
    assert comp.update(0.0, 0.1, 0.2, 0.0, 0.0) == pytest.approx((0.1, 0.2))
    r, p = comp.update(0.1, math.nan, 0.2, 0.5, 0.0)
    assert math.isnan(r) and p == 0.2
    # after a 5 s gap at constant speed there is no acceleration error left to remove
    assert comp.update(5.1, 0.1, 0.2, 0.5, 0.0) == pytest.approx((0.1, 0.2))


def test_negative_tau_is_refused():
    """A negative time constant is a configuration error."""
    with pytest.raises(ValueError, match="tau_s"):
        AttitudeCompensator(-1.0)


def test_inclinometer_errors_match_design():
    """Braking at a_c reads ~8.7 deg nose-down, v*omega = 1.35 reads ~7.8 deg left-up (DESIGN.md §3)."""
    _, pitch = apparent_attitude(0.0, 0.0, -1.5, 0.0)
    roll, _ = apparent_attitude(0.0, 0.0, 0.0, 1.35)
    assert math.degrees(pitch) == pytest.approx(8.70, abs=0.01)
    assert math.degrees(roll) == pytest.approx(7.84, abs=0.01)


@given(
    roll=st.floats(-0.8, 0.8),
    pitch=st.floats(-0.8, 0.8),
    a=st.floats(-3.0, 3.0),
    vw=st.floats(-3.0, 3.0),
)
def test_compensation_inverts_the_error(roll, pitch, a, vw):
    """compensate_attitude recovers the true attitude from an accelerated reading."""
    r_m, p_m = apparent_attitude(roll, pitch, a, vw)
    r, p = compensate_attitude(r_m, p_m, a, vw)
    assert r == pytest.approx(roll, abs=1e-9) and p == pytest.approx(pitch, abs=1e-9)


def test_filter_steps_the_first_order_lag_exactly():
    """An unset filter starts at e_raw; from zero it covers 1 - 1/e of a step in one tau, in one
    call or in many; tau = 0 follows e_raw at once."""
    f = AccelerationErrorFilter(0.4)
    assert f.step(0.1, (0.1, -0.2)) == (0.1, -0.2)
    f.error = (0.0, 0.0)
    assert f.step(0.4, (0.1, -0.2)) == pytest.approx(
        (0.1 * (1 - math.exp(-1)), -0.2 * (1 - math.exp(-1)))
    )
    g = AccelerationErrorFilter(0.4)
    g.error = (0.0, 0.0)
    for _ in range(40):
        g.step(0.01, (0.1, -0.2))
    assert g.error == pytest.approx(f.error, abs=1e-15)
    h = AccelerationErrorFilter(0.0)
    h.error = (0.3, 0.3)
    assert h.step(0.01, (0.1, -0.2)) == (0.1, -0.2)


steps = st.lists(
    st.tuples(
        st.floats(-0.6, 0.6),  # true roll
        st.floats(-0.6, 0.6),  # true pitch
        st.floats(-3.0, 3.0),  # a
        st.floats(-2.0, 2.0),  # v*omega
        st.floats(0.0, 0.3),  # dt
    ),
    min_size=1,
    max_size=12,
)


@given(tau=st.sampled_from([0.0, 0.05, 0.3, 2.0]), seq=steps)
def test_compensator_is_the_exact_inverse_of_the_filtered_model(tau, seq):
    """Readings made by the model (true + filtered e_raw) are turned back into the true
    attitude step by step, given the same accelerations, whatever the motion."""
    sensor = AccelerationErrorFilter(tau)
    comp = AttitudeCompensator(tau)
    for roll, pitch, a, vw, dt in seq:
        er, ep = sensor.step(dt, acceleration_error(roll, pitch, a, vw))
        got = comp.compensate(dt, roll + er, pitch + ep, a, vw)
        assert got == pytest.approx((roll, pitch), abs=1e-9)
        assert comp.error_rad == pytest.approx((er, ep), abs=1e-9)


def test_compensate_passes_non_finite_through_and_restarts_after_gaps():
    """A NaN is returned untouched and leaves the state alone; a gap over 1 s starts again at
    the steady state of the given accelerations."""
    comp = AttitudeCompensator(0.5)
    r_m, p_m = apparent_attitude(0.1, 0.05, -1.0, 0.4)
    assert comp.compensate(0.0, r_m, p_m, -1.0, 0.4) == pytest.approx((0.1, 0.05), abs=1e-12)
    state = comp.error_rad
    r, p = comp.compensate(0.1, math.nan, 0.2, 0.0, 0.0)
    assert math.isnan(r) and p == 0.2 and comp.error_rad == state
    r_m, p_m = apparent_attitude(-0.2, 0.3, 1.2, -0.5)
    assert comp.compensate(5.0, r_m, p_m, 1.2, -0.5) == pytest.approx((-0.2, 0.3), abs=1e-12)


def test_steady_state_compensation_is_the_closed_form_inverse():
    """tau = 0 (and any first reading) is compensate_attitude, the closed-form inverse."""
    comp = AttitudeCompensator(0.0)
    for a, vw in ((-1.5, 0.0), (0.0, 1.35), (0.8, -0.9)):
        r_m, p_m = apparent_attitude(0.2, -0.1, a, vw)
        assert comp.compensate(0.1, r_m, p_m, a, vw) == compensate_attitude(r_m, p_m, a, vw)
