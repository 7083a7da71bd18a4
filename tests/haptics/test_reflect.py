"""Matcher and inverse (f1, f2, f3 of eq 31-32), the spring parameters of eq 30 / Table 4, the
DirectX -> Linux scaling and the packed struct ff_effect bytes."""

import ctypes
import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from rcs.haptics.ffeffect import (
    EV_FF,
    FF_AUTOCENTER,
    FF_CONSTANT,
    FF_GAIN,
    FF_RUMBLE,
    FF_SPRING,
    Condition,
    Effect,
    constant_effect,
    dx_to_linux,
    effect_bytes,
    round_half_away,
    rumble_effect,
    spring_effect,
)
from rcs.haptics.matcher import AxisMatcher, Matcher
from rcs.haptics.spring import SpringParams, oriented, reflect, reflect_decision
from rcs.supervisor import Intent, Measured, Mode, Supervisor
from vehicle import VehicleParams, bounds_at
from vehicle.prediction import TerrainPrediction, TerrainSample, TerrainStatus

P = VehicleParams()
W_MAX = P.omega_max_rad_s
LINEAR = Matcher.for_vehicle(P.v_max_mps, P.v_rev_max_mps, W_MAX)
R = math.radians


def test_linear_matcher_maps_full_deflection_to_the_limits():
    """q = 1 is v_max, q = -1 is v_rev_max backwards, and q = 1 on X is omega_max."""
    assert LINEAR.command(1.0, 1.0) == (P.v_max_mps, W_MAX)
    assert LINEAR.command(-1.0, -0.5) == (-P.v_rev_max_mps, -0.5 * W_MAX)
    assert LINEAR.command(3.0, 0.0) == (P.v_max_mps, 0.0)  # positions are clamped


def test_f2_f3_are_eq_31_32_with_the_linear_matcher():
    """f2 = 1e4 (lo + hi) / 2 w_max and f3 = 1e4 (hi - lo) / 2 w_max, hi/lo clipped to +/-w_max."""
    lo, hi = R(-30), R(60)
    f2, f3 = LINEAR.f2_f3(lo, hi)
    assert f2 == pytest.approx(1e4 * 0.5 * (-30 + 60) / 90)
    assert f3 == pytest.approx(1e4 * 0.5 * (60 + 30) / 90)
    assert LINEAR.f2_f3(-10.0, 10.0) == pytest.approx((0.0, 1e4))
    assert LINEAR.f1(0.43) == pytest.approx(5000.0)


def test_c1_leaves_the_dx_range_and_is_clamped():
    """Roll 35, h 0.70: eq 31-32 give f2 = -15625, f3 = -5625 (DESIGN.md's -15629/-5629 used g =
    9.81); reflect() clamps to offset -1e4 and deadband 0, never a negative u16 deadband."""
    b = bounds_at(P, R(35), 0.0, 0.3)
    f2, f3 = LINEAR.f2_f3(b.omega_lb_rad_s, b.omega_ub_rad_s)
    assert f2 == pytest.approx(-15625.06, abs=0.01)
    assert f3 == pytest.approx(-5625.06, abs=0.01)
    springs = reflect(LINEAR, 0.0, b.omega_lb_rad_s, b.omega_ub_rad_s)
    assert springs.x.center == -1e4 and springs.x.deadband == 0.0
    assert dx_to_linux(springs.x).deadband == 0


@given(
    expo=st.floats(0.0, 1.0),
    dz=st.floats(0.0, 0.3),
    x=st.floats(-1.0, 1.0),
)
def test_matcher_inverse_is_exact(expo, dz, x):
    """M^-1(M(x)) = x outside the dead zone for every expo and dead zone, both directions."""
    m = AxisMatcher(0.86, 0.43, expo, dz)
    if abs(x) > dz + 1e-6:
        assert m.position(m.velocity(x)) == pytest.approx(x, abs=1e-9)
    elif abs(x) <= dz:
        assert m.velocity(x) == 0.0


def test_dead_zone_moves_the_walls_outwards():
    """With a 10 % dead zone v_max/2 is commanded at x = 0.1 + 0.5 * 0.9, and f1 puts the wall there."""
    m = Matcher.for_vehicle(0.86, 0.43, W_MAX, dead_zone_v=0.1)
    assert m.v.velocity(0.55) == pytest.approx(0.43)
    assert m.f1(0.43) == pytest.approx(5500.0)
    assert m.f1(0.0) == 0.0


def test_expo_f2_f3_use_the_inverse():
    """With an expo matcher f2 = (M^-1(hi) + M^-1(lo)) / 2 and f3 = (M^-1(hi) - M^-1(lo)) / 2."""
    m = Matcher.for_vehicle(0.86, 0.43, W_MAX, expo=0.6)
    lo, hi = R(-20), R(45)
    qlo, qhi = m.omega.position(lo), m.omega.position(hi)
    assert m.f2_f3(lo, hi) == pytest.approx((5e3 * (qhi + qlo), 5e3 * (qhi - qlo)))
    assert m.omega.velocity(qhi) == pytest.approx(hi)
    assert abs(qhi) > hi / W_MAX  # expo: a given rate needs more deflection than linear


def test_y_axis_is_the_paper_one_sided_wall():
    """Y: offset f1(v_d), deadband 1e2, positive side 1e4/1e4, negative side 0 (§5.2)."""
    y = reflect(LINEAR, 0.43, -W_MAX, W_MAX).y
    assert y == SpringParams(5000.0, 100.0, 1e4, 0.0, 1e4, 0.0)
    assert y.force(4000.0) == 0.0  # below v_d: no force (pull back freely)
    assert y.force(5100.0) == 0.0  # inside the deadband
    assert y.force(6100.0) == pytest.approx(-1000.0)  # pushed back with k = 1e4
    assert y.force(-9000.0) == 0.0  # negative side coefficient 0


def test_x_axis_is_a_channel_around_the_omega_bounds():
    """X: offset f2, deadband f3, both sides 1e4: no force inside [f2 - f3, f2 + f3], pushed back outside."""
    x = reflect(LINEAR, 0.86, R(-90), R(-12.765)).x
    assert x.center == pytest.approx(1e4 * 0.5 * (-90 - 12.765) / 90)
    lo, hi = x.center - x.deadband, x.center + x.deadband
    assert hi == pytest.approx(-1e4 * 12.765 / 90)
    assert x.force(hi - 1.0) == 0.0 and x.force(lo + 1.0) == 0.0
    assert x.force(hi + 500.0) == pytest.approx(-500.0)
    assert x.force(-1e4 - 500.0) == pytest.approx(500.0)
    assert x.force(1e6) == -1e4  # saturation


def test_inverting_an_axis_negates_centre_and_swaps_sides():
    """Device axes pointing the other way: centre negated, right/left coefficients and saturations swapped."""
    y = reflect(LINEAR, 0.43, -W_MAX, W_MAX).y
    dev = oriented(reflect(LINEAR, 0.43, -W_MAX, W_MAX), invert_x=True, invert_y=True).y
    assert dev == SpringParams(-5000.0, 100.0, 0.0, 1e4, 0.0, 1e4)
    for q in (-7000.0, -5000.0, 0.0, 6000.0):
        assert dev.force(-q) == pytest.approx(-y.force(q))  # the same physical spring


def test_decision_gives_the_springs():
    """A supervisor decision maps straight to the force parameters (its v_d and omega bounds)."""
    side = TerrainPrediction(
        TerrainStatus.OK,
        (TerrainSample(0.3, R(14), 0.0),),
        unknown_distance_m=3.0,
    )
    d = Supervisor(Mode.FULL, P).step(0.1, Intent(0.3, 0.0), side, Measured(v_mps=0.3))
    springs = reflect_decision(LINEAR, d)
    assert springs == reflect(LINEAR, d.v_d_mps, d.omega_lb_rad_s, d.omega_ub_rad_s)
    assert springs.x.center < 0  # left turns capped: the channel's centre moves right
    stop = Supervisor(Mode.FULL, P).step(0.1, Intent(0.3, 0.0, deadman=False), side, Measured())
    stopped = reflect_decision(LINEAR, stop)
    assert stopped.y.center == 0.0 and stopped.x.center == 0.0 and stopped.x.deadband == 0.0


@pytest.mark.parametrize(
    ("x", "want"), [(0.5, 1), (-0.5, -1), (1.5, 2), (-2.5, -3), (0.49, 0), (16383.5, 16384)]
)
def test_round_half_away_from_zero(x, want):
    """Halves round away from zero (not to even, as Python's round does)."""
    assert round_half_away(x) == want


def test_dx_to_linux_scaling():
    """hid-pidff: centre/coefficients x 0x7FFF/1e4, saturations/deadband x 0xFFFF/1e4, half away from zero."""
    c = dx_to_linux(SpringParams(5000.0, 100.0, 1e4, -1e4, 1e4, 5000.0))
    assert (c.center, c.deadband) == (16384, 655)
    assert (c.right_coeff, c.left_coeff) == (32767, -32767)
    assert (c.right_saturation, c.left_saturation) == (65535, 32768)
    c2 = dx_to_linux(SpringParams(-5000.0, 5000.0, 0.0, 0.0, 0.0, 0.0))
    assert (c2.center, c2.deadband) == (-16384, 32768)
    signed = dx_to_linux(SpringParams(0.0, 5000.0, 0, 0, 0, 0), deadband_full=0x7FFF)
    assert signed.deadband == 16384
    over = dx_to_linux(SpringParams(-3e4, -50.0, 2e4, -2e4, 2e4, -1.0))
    assert (over.center, over.deadband, over.right_coeff, over.left_saturation) == (
        -32767,
        0,
        32767,
        0,
    )


def test_effect_layout_matches_python_evdev():
    """Our ctypes struct ff_effect has evdev.ff.Effect's size and packs to identical bytes."""
    from evdev import ff

    assert ctypes.sizeof(Effect) == ctypes.sizeof(ff.Effect)
    assert ctypes.sizeof(Condition) == 12
    ours = spring_effect(reflect(LINEAR, 0.43, R(-90), R(-12.765)), effect_id=3)
    theirs = ff.Effect()
    theirs.type, theirs.id, theirs.direction = ours.type, ours.id, ours.direction
    for i in range(2):
        for name, *_ in Condition._fields_:
            setattr(theirs.u.ff_condition_effect[i], name, getattr(ours.u.condition[i], name))
    assert effect_bytes(ours) == bytes(memoryview(theirs).cast("B"))


def test_constants_match_evdev():
    """The kernel ABI numbers used here are evdev.ecodes' values."""
    from evdev import ecodes

    assert (EV_FF, FF_SPRING, FF_CONSTANT, FF_RUMBLE) == (
        ecodes.EV_FF,
        ecodes.FF_SPRING,
        ecodes.FF_CONSTANT,
        ecodes.FF_RUMBLE,
    )
    assert (FF_GAIN, FF_AUTOCENTER) == (ecodes.FF_GAIN, ecodes.FF_AUTOCENTER)


def hexbytes(b: bytes) -> str:
    return b.hex(" ")


def test_packed_bytes_for_the_paper_parameter_sets():
    """The two §5.2 parameter sets packed into one FF_SPRING (device axes inverted, x86-64 layout):
    Y (pitch): v_d = 0.43 m/s -> offset 5000, deadband 100, one-sided; X (roll): roll 20 / pitch 10
    at h 0.70 -> omega in [-90, -12.77] deg/s -> f2 = -5709.19, f3 = 4290.81."""
    b = bounds_at(P, R(20), R(10), 0.5)
    springs = reflect(LINEAR, 0.43, b.omega_lb_rad_s, b.omega_ub_rad_s)
    assert springs.x.center == pytest.approx(-5709.188, abs=1e-3)
    assert springs.x.deadband == pytest.approx(4290.812, abs=1e-3)
    dev = oriented(springs, invert_x=True, invert_y=True)
    e = spring_effect(dev, effect_id=0)
    raw = effect_bytes(e)
    off = Effect.u.offset  # 16 on x86-64; computed, never assumed
    x, y = raw[off : off + 12], raw[off + 12 : off + 24]
    # X: right/left saturation 65535, coefficients 32767, deadband 28120, centre +18707
    assert hexbytes(x) == "ff ff ff ff ff 7f ff 7f d8 6d 13 49"
    # Y: right sat 0, left sat 65535, right coeff 0, left coeff 32767, deadband 655, centre -16384
    assert hexbytes(y) == "00 00 ff ff 00 00 ff 7f 8f 02 00 c0"
    assert raw[:2] == bytes([FF_SPRING, 0]) and raw[2:4] == b"\x00\x00"  # type, id 0


def test_constant_effect_direction_follows_ff_memless():
    """A push to the right (+x) comes from the left: direction 0x4000; a push back (+y) is 0x8000."""
    right = constant_effect(5000.0, 0.0)
    assert (right.direction, right.u.constant.level) == (0x4000, 16384)
    back = constant_effect(0.0, 1e4)
    assert (back.direction, back.u.constant.level) == (0x8000, 32767)
    forward = constant_effect(0.0, -2500.0)
    assert forward.direction == 0
    assert constant_effect(0.0, 0.0).u.constant.level == 0


def test_rumble_strength():
    """Rumble strength 1 is full strong / half weak motor."""
    r = rumble_effect(1.0)
    assert (r.u.rumble.strong_magnitude, r.u.rumble.weak_magnitude) == (65535, 32768)
    assert rumble_effect(-1.0).u.rumble.strong_magnitude == 0
