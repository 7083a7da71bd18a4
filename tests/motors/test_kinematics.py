"""Differential-drive kinematics (signs, round trip, clamping) and the acceleration limiter."""

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from mas.motors.kinematics import DriveGeometry, TwistLimiter, track_speeds, twist_from_tracks

G = DriveGeometry(track_width_m=0.48, sprocket_radius_m=0.08, gear_ratio=20.0, max_rpm=3000.0)


def test_left_turn_slows_left_track():
    """Positive omega (left turn) gives v - wW/2 on the left and v + wW/2 on the right."""
    left, right = track_speeds(0.5, 1.0, 0.48)
    assert left == pytest.approx(0.26) and right == pytest.approx(0.74)


def test_hand_worked_rpm():
    """1 m/s on an 8 cm sprocket through 20:1 is 60*20/(2*pi*0.08) = 2387.3 motor RPM."""
    cmd = G.motor_command(1.0, 0.0)
    assert cmd.left_rpm == pytest.approx(2387.324, abs=1e-3)
    assert cmd.right_rpm == pytest.approx(2387.324, abs=1e-3)
    assert not cmd.saturated


def test_direction_flips_sign_of_one_motor():
    """A mirrored right motor (direction -1) gets a negative RPM for forward motion."""
    g = DriveGeometry(right_direction=-1)
    cmd = g.motor_command(0.5, 0.0)
    assert cmd.left_rpm > 0 and cmd.right_rpm == pytest.approx(-cmd.left_rpm)
    assert g.twist(cmd.left_rpm, cmd.right_rpm) == pytest.approx((0.5, 0.0))


@given(
    st.floats(min_value=-1.2, max_value=1.2),
    st.floats(min_value=-3.0, max_value=3.0),
    st.sampled_from([1, -1]),
    st.sampled_from([1, -1]),
)
def test_round_trip(v, w, dl, dr):
    """Within max_rpm, (v, omega) -> motor RPM -> (v, omega) returns the input."""
    g = DriveGeometry(left_direction=dl, right_direction=dr, max_rpm=1e6)
    cmd = g.motor_command(v, w)
    v2, w2 = g.twist(cmd.left_rpm, cmd.right_rpm)
    assert v2 == pytest.approx(v, abs=1e-9) and w2 == pytest.approx(w, abs=1e-9)


def test_tracks_round_trip():
    """twist_from_tracks inverts track_speeds."""
    assert twist_from_tracks(*track_speeds(-0.3, 0.7, 0.5), 0.5) == pytest.approx((-0.3, 0.7))


def test_clamp_keeps_curvature():
    """Beyond max_rpm both motors scale together: the turn radius v/omega is unchanged."""
    v, w = 1.2, 2.0
    cmd = G.motor_command(v, w)
    assert cmd.saturated
    assert max(abs(cmd.left_rpm), abs(cmd.right_rpm)) == pytest.approx(3000.0)
    v2, w2 = G.twist(cmd.left_rpm, cmd.right_rpm)
    assert v2 / w2 == pytest.approx(v / w)


def test_nonfinite_command_stops():
    """A NaN speed becomes a zero command, flagged as saturated."""
    cmd = G.motor_command(float("nan"), 0.0)
    assert (cmd.left_rpm, cmd.right_rpm, cmd.saturated) == (0.0, 0.0, True)


def test_geometry_validation():
    """Non-positive sizes and directions other than +-1 are rejected."""
    with pytest.raises(ValueError):
        DriveGeometry(sprocket_radius_m=0.0)
    with pytest.raises(ValueError):
        DriveGeometry(left_direction=2)


def test_ramp_conversion():
    """A track acceleration converts to motor RPM/s with the same factor as speed."""
    assert G.ramp_rpm_per_s(1.5) == pytest.approx(1.5 * G.rpm_per_mps)


def test_limiter_trapezoid():
    """From rest, v rises by a_c*dt per step until it reaches the target."""
    lim = TwistLimiter(accel_mps2=1.5)
    vs = [lim.step(0.86, 0.0, 0.1)[0] for _ in range(8)]
    assert vs[:5] == pytest.approx([0.15, 0.30, 0.45, 0.60, 0.75])
    assert vs[5:] == pytest.approx([0.86, 0.86, 0.86])


def test_limiter_brakes_at_decel_and_override():
    """Slowing uses decel_mps2, or a gentler per-step override (pitch-safe stop)."""
    lim = TwistLimiter(accel_mps2=1.5, decel_mps2=1.0)
    lim.reset(0.8)
    assert lim.step(0.0, 0.0, 0.1)[0] == pytest.approx(0.7)
    assert lim.step(0.0, 0.0, 0.1, decel_mps2=0.5)[0] == pytest.approx(0.65)


def test_limiter_reversal_stops_at_zero_first():
    """A reversal brakes to zero in the step that crosses it, never overshooting past zero."""
    lim = TwistLimiter(accel_mps2=1.5, decel_mps2=1.5)
    lim.reset(0.1)
    assert lim.step(-0.5, 0.0, 0.1)[0] == 0.0
    assert lim.step(-0.5, 0.0, 0.1)[0] == pytest.approx(-0.15)


def test_limiter_omega_rate_and_nan():
    """omega changes at most alpha*dt when limited; NaN targets are treated as a stop."""
    lim = TwistLimiter(accel_mps2=1.5, omega_accel_rad_s2=math.radians(180))
    _, w = lim.step(0.0, math.radians(90), 0.1)
    assert w == pytest.approx(math.radians(18))
    lim.reset(0.5, 1.0)
    v, w = lim.step(float("nan"), float("nan"), 0.1)
    assert v == pytest.approx(0.35) and w == pytest.approx(1.0 - math.radians(18))


def test_limiter_ignores_bad_dt():
    """A zero, negative or NaN time step leaves the state unchanged."""
    lim = TwistLimiter(accel_mps2=1.5)
    lim.reset(0.3, 0.1)
    for dt in (0.0, -0.1, float("nan")):
        assert lim.step(0.8, 0.5, dt) == (0.3, 0.1)
