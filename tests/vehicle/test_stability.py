"""Hand-worked cases for the stability model and its sign conventions."""

import math

import pytest

from vehicle import (
    G,
    PitchAction,
    PitchCase,
    RollRegion,
    VehicleParams,
    bounds_at,
    classify_pitch,
    classify_roll,
    margins,
    terrain_params,
)
from vehicle.stability import reach_speed

P70 = VehicleParams()
P25 = VehicleParams(cg_height_m=0.25)
R = math.radians

# DESIGN.md §6 hand-checked values: (params, roll, pitch, v) -> a_lb, a_ub, vw_lb, vw_ub, w_lb, w_ub (deg/s), case, region
HAND = [
    (P70, 0, 0, 0.5, -4.903, 4.903, -3.362, 3.362, -224.0, 224.0, "none", "A"),
    (P70, 20, 10, 0.5, -2.835, 6.241, -6.415, -0.192, -427.4, -12.77, "none", "B1"),
    (P25, 0, 0, 0.5, -13.73, 13.73, -9.414, 9.414, -627.2, 627.2, "none", "A"),
]


@pytest.mark.parametrize("case", HAND, ids=["h70-flat", "h70-r20-p10", "h25-flat"])
def test_hand_checked_bounds(case):
    """The bounds match the DESIGN.md hand-checked table to 0.1 %."""
    p, roll, pitch, v, *want = case
    b = bounds_at(p, R(roll), R(pitch), v)
    got = [
        b.a_lb,
        b.a_ub,
        b.vw_lb,
        b.vw_ub,
        math.degrees(b.omega_lb_rad_s),
        math.degrees(b.omega_ub_rad_s),
    ]
    for g, w in zip(got, want[:6], strict=True):
        assert g == pytest.approx(w, rel=1e-3, abs=2e-3)
    assert b.pitch_case.value == want[6]
    assert b.roll_region.value == want[7]


def test_terrain_params_signs():
    """Nose down is positive pitch (k_Xb < 0) and left side up is positive roll (k_Yb > 0)."""
    kx, ky, kz = terrain_params(0.0, R(10))
    assert kx < 0 and ky == 0 and kz < 1
    kx, ky, kz = terrain_params(R(10), 0.0)
    assert kx == 0 and ky > 0
    assert sum(k * k for k in terrain_params(R(17), R(-23))) == pytest.approx(1.0)


def test_nose_down_lowers_braking_bound():
    """Facing downhill (pitch > 0), the vehicle tolerates less braking: a_lb rises towards zero."""
    flat = bounds_at(P70, 0, 0, 0)
    down = bounds_at(P70, 0, R(20), 0)
    up = bounds_at(P70, 0, R(-20), 0)
    assert flat.a_lb < down.a_lb < 0
    assert up.a_ub < flat.a_ub  # nose up: less forward acceleration before pitching backward
    # hand-worked: a_lb = -g (0.5 cos20 - sin20) = -g (0.46985 - 0.34202)
    assert down.a_lb == pytest.approx(-G * (0.5 * math.cos(R(20)) - math.sin(R(20))))


def test_left_side_up_restricts_left_turns():
    """With the left side up, a right roll-over is nearer, so the upper vw bound (left turns) shrinks."""
    b = bounds_at(P70, R(20), 0, 0.5)
    assert b.vw_ub < 3.362 and b.vw_lb < -3.362
    assert b.roll_region is RollRegion.B1  # omega capped above


def test_reverse_flips_omega_interval():
    """Reversing maps v*omega in [L, U] to omega in [-U/s, -L/s] with s capped by v_rev_max."""
    fwd = bounds_at(P70, R(20), R(10), 0.5)
    rev = bounds_at(P70, R(20), R(10), -0.3)
    s = reach_speed(P70, -0.3, P70.d_tr_m)
    assert s == P70.v_rev_max_mps
    assert rev.omega_lb_rad_s == pytest.approx(-fwd.vw_ub / s)
    assert rev.omega_ub_rad_s == pytest.approx(-fwd.vw_lb / s)


def test_reach_speed_is_eq29_divisor():
    """s(d) = min(sqrt(v^2 + 2 a_c d), v_max); with Table 5 it is v_max at D_tr for any v >= 0."""
    assert reach_speed(P70, 0.0, 0.68) == P70.v_max_mps
    assert reach_speed(P70, 0.1, 0.01) == pytest.approx(math.sqrt(0.01 + 0.03))


@pytest.mark.parametrize(
    ("a_lb", "a_ub", "case", "action"),
    [
        (-5, 5, PitchCase.NONE, PitchAction.FREE),
        (-5, 1, PitchCase.POTENTIAL_CW, PitchAction.HOLD),
        (-5, -0.5, PitchCase.POTENTIAL_CW, PitchAction.STOP),
        (-5, -2, PitchCase.ABSOLUTE, PitchAction.STOP),
        (-1, 5, PitchCase.POTENTIAL_CCW, PitchAction.STOP),
        (2, 5, PitchCase.ABSOLUTE, PitchAction.STOP),
    ],
)
def test_table2_first_match(a_lb, a_ub, case, action):
    """Table 2 is evaluated first-match top to bottom with a_c = 1.5."""
    assert classify_pitch(a_lb, a_ub, 1.5) == (case, action)


@pytest.mark.parametrize(
    ("w_lb", "w_ub", "region"),
    [(-5, 5, "A"), (-5, 1, "B1"), (-1, 5, "B2"), (-1, 1, "B1"), (-5, -3, "C1"), (3, 5, "C2")],
)
def test_table3_first_match(w_lb, w_ub, region):
    """Table 3 is evaluated first-match top to bottom with omega_max = 2."""
    assert classify_roll(w_lb, w_ub, 2.0).value == region


def test_static_nogo_on_steep_side_slope():
    """At roll 35 deg and h 0.70 standing still is already past the roll-right bound."""
    b = bounds_at(P70, R(35), 0, 0)
    assert b.vw_ub < 0 and b.static_nogo
    assert b.roll_region is RollRegion.C1


def test_margins_name_the_tipping_direction():
    """A hard stop downhill tips forward, a fast left turn on the flat rolls right."""
    down = margins(P70, 0, R(15), -P70.a_c_mps2 * 3, 0)
    assert down.minimum < 0 and down.worst_kind == "pitch_forward"
    turn = margins(P70, 0, 0, 0, 4.0)
    assert turn.minimum < 0 and turn.worst_kind == "roll_right"
    assert margins(P70, 0, 0, 0, 0).minimum == pytest.approx(3.362 / G, rel=1e-3)


def test_params_reject_nonpositive():
    """A zero or NaN parameter is refused with the field's name."""
    with pytest.raises(ValueError, match="cg_height_m"):
        VehicleParams(cg_height_m=0.0)
    with pytest.raises(ValueError, match="a_c_mps2"):
        VehicleParams(a_c_mps2=float("nan"))
