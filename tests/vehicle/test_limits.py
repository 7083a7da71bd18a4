"""The shared safety envelope (vehicle/limits.py), the paper's tables on one attitude
(vehicle/tables.py), against hand-worked cases."""

import math
from collections.abc import Sequence

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vehicle import G, VehicleParams, bounds_at
from vehicle.limits import (
    Constraint,
    LimitOptions,
    MotionState,
    effective_latency,
    envelope,
    stop_speed,
)
from vehicle.prediction import SampleFlag, TerrainPrediction, TerrainSample, TerrainStatus
from vehicle.stability import PitchCase, RollRegion
from vehicle.tables import paper_sample, table_limits

R = math.radians
P70 = VehicleParams()
P25 = VehicleParams(cg_height_m=0.25)
OPTS = LimitOptions()
T = OPTS.latency_s  # the envelope's latency (two cycles by default)
W_MAX = P70.omega_max_rad_s


def flat(
    n: int = 6,
    step: float = 0.2,
    unknown: float = 3.0,
    behind: float = 0.0,
    status: TerrainStatus = TerrainStatus.OK,
    extra: Sequence[TerrainSample] = (),
) -> TerrainPrediction:
    """A prediction of flat ground ahead plus ``extra`` samples, sorted by distance."""
    samples = [TerrainSample(step * (i + 1), 0.0, 0.0) for i in range(n)]
    samples.extend(extra)
    samples.sort(key=lambda s: s.distance_m)
    return TerrainPrediction(
        status,
        tuple(samples[:8]),
        unknown_distance_m=unknown,
        sensed_distance_m=unknown,
        known_behind_m=behind,
    )


# Hand-worked bounds beyond DESIGN.md's three (formulas written out in docs/supervisor.md):
# (params, roll, pitch, v) -> a_lb, a_ub, vw_lb, vw_ub, omega_lb, omega_ub (deg/s), case, region
HAND = [
    (P70, 0, 20, 0.5, -1.2535, 7.9617, -3.1595, 3.1595, -210.50, 210.50, "potential_ccw", "A"),
    (P70, 0, -25, 0.5, -8.5884, 0.2995, -3.0473, 3.0473, -203.02, 203.02, "potential_cw", "A"),
    (P25, 30, 0, 0.5, -11.8899, 11.8899, -13.0564, 3.2498, -869.86, 216.51, "none", "A"),
    (P70, 35, 0, 0.3, -4.0166, 4.0166, -8.3791, -2.8706, -558.24, -191.25, "none", "C1"),
    (P70, 20, 10, -0.3, -2.8347, 6.2405, -6.4146, -0.1916, 25.531, 854.72, "none", "B2"),
    (P70, -15, 5, 0.2, -3.8635, 5.5729, -0.7069, 5.7638, -47.094, 384.00, "none", "B2"),
]


@pytest.mark.parametrize(
    "case", HAND, ids=["h70-p20", "h70-p-25", "h25-r30", "h70-r35", "h70-rev", "h70-r-15"]
)
def test_more_hand_checked_bounds(case):
    """bounds_at matches hand-worked eq 26/28/29 values (incl. reverse and C1) to 0.01 %."""
    p, roll, pitch, v, *want = case
    b = bounds_at(p, R(roll), R(pitch), v)
    got = [b.a_lb, b.a_ub, b.vw_lb, b.vw_ub, math.degrees(b.omega_lb_rad_s)]
    got.append(math.degrees(b.omega_ub_rad_s))
    for g, w in zip(got, want[:6], strict=True):
        assert g == pytest.approx(w, rel=1e-4, abs=1e-3)
    assert (b.pitch_case.value, b.roll_region.value) == (want[6], want[7])


def test_stop_speed_solves_latency_plus_braking():
    """stop_speed gives v with v*T + v^2/2a = d exactly, and 0 at or before the stop point."""
    v = stop_speed(0.3, 1.5, 0.1)
    assert v == pytest.approx(-0.15 + math.sqrt(0.0225 + 0.9))
    assert v * 0.1 + v * v / 3.0 == pytest.approx(0.3)
    assert stop_speed(0.0, 1.5, 0.1) == 0.0 and stop_speed(-1.0, 1.5, 0.1) == 0.0


def test_flat_known_ground_is_free():
    """On flat, well-sensed ground nothing but the vehicle's own limits applies."""
    lim = envelope(P70, flat(), MotionState(v_mps=0.5, v_intended_mps=0.5), OPTS)
    assert lim.v_ub_mps == P70.v_max_mps
    assert (lim.omega_lb_rad_s, lim.omega_ub_rad_s) == (-W_MAX, W_MAX)
    assert lim.v_reason.constraint is Constraint.FREE
    assert lim.accel_lb_mps2 == -P70.a_c_mps2 and lim.accel_ub_mps2 == P70.a_c_mps2


def test_no_go_sample_caps_speed_to_stop_before_it():
    """A remembered side slope (roll 30: statically unstable) at 0.40 m caps v at stop_speed(0.30)."""
    hazard = TerrainSample(0.40, R(30), 0.0, SampleFlag.REMEMBERED)
    t = flat(n=1, step=0.2, extra=[hazard, TerrainSample(0.8, R(-25), 0.0)])
    lim = envelope(P70, t, MotionState(v_mps=0.8, v_intended_mps=0.86), OPTS)
    assert lim.v_ub_mps == pytest.approx(stop_speed(0.40 - 0.10, 1.5, T))
    r = lim.v_reason
    assert r.constraint is Constraint.HAZARD and r.nogo == "static"
    assert r.sample is hazard and r.distance_m == pytest.approx(0.40)
    assert r.roll_region is RollRegion.C1
    assert "REMEMBERED" in r.describe() and "0.40 m" in r.describe()
    # the roll -25 sample beyond the hazard is unreachable, so it does not limit omega
    assert (lim.omega_lb_rad_s, lim.omega_ub_rad_s) == (-W_MAX, W_MAX)


def test_turning_only_region_is_no_go_in_full_but_b1_in_paper():
    """Roll 20 / pitch 10 at h 0.70: the paper allows driving with omega <= -12.77 deg/s, full stops before it."""
    sample = TerrainSample(0.68, R(20), R(10))
    paper = table_limits(P70, sample, 0.5)
    assert paper.v_ub_mps == P70.v_max_mps
    assert math.degrees(paper.omega_ub_rad_s) == pytest.approx(-12.77, abs=0.01)
    assert paper.omega_ub_reason.roll_region is RollRegion.B1
    near = TerrainSample(0.3, R(20), R(10))
    full = envelope(P70, flat(n=1, step=0.1, extra=[near]), MotionState(v_mps=0.5), OPTS)
    assert full.v_reason.nogo == "static"
    assert full.v_ub_mps == pytest.approx(stop_speed(0.2, 1.5, T))


def test_current_attitude_is_a_constraint():
    """Standing on a statically unstable side slope (inclinometer roll 32) allows no speed at all."""
    lim = envelope(P70, flat(), MotionState(v_mps=0.2, roll_rad=R(32)), OPTS)
    assert lim.v_ub_mps == 0.0
    assert lim.v_reason.sample is not None and lim.v_reason.sample.flags == SampleFlag.CURRENT
    assert lim.v_reason.distance_m == 0.0


def test_margin_shrinks_every_bound():
    """With margin m the omega bound is ((vw_ub - m g) / s); at 0 margin it is eq 29's raw value."""
    t = flat(n=1, extra=[TerrainSample(0.5, R(12), 0.0)])
    state = MotionState(v_mps=0.3, v_intended_mps=0.3)
    s = min(math.sqrt((0.3 + 1.5 * T) ** 2 + 2 * 1.5 * 0.5), 0.86)
    _, vw_ub = (
        -G * (math.sin(R(12)) + 0.24 / 0.7 * math.cos(R(12))),
        -G * (math.sin(R(12)) - 0.24 / 0.7 * math.cos(R(12))),
    )
    for margin in (0.0, 0.05, 0.1):
        lim = envelope(P70, t, state, LimitOptions(margin_g=margin))
        assert lim.omega_ub_rad_s == pytest.approx((vw_ub - margin * G) / s)
        assert lim.omega_ub_reason.constraint is Constraint.ROLL


def test_hold_near_stops_acceleration_far_does_not():
    """A potential-CW uphill (pitch -22) next to the vehicle holds v (plus what its margined a_ub
    allows over one latency, the ramp's own bound); the same hill 1.2 m away does not."""
    hill = TerrainSample(0.1, 0.0, R(-22))
    near = envelope(P70, flat(extra=[hill]), MotionState(v_mps=0.3, v_intended_mps=0.8), OPTS)
    a_ub = G * (0.5 * math.cos(R(-22)) + math.sin(R(-22))) - OPTS.margin_g * G
    assert 0.0 < a_ub < P70.a_c_mps2
    assert near.v_ub_mps == pytest.approx(0.3 + a_ub * T)
    assert near.accel_ub_mps2 == pytest.approx(a_ub)
    assert near.v_reason.constraint is Constraint.HOLD
    assert near.v_reason.pitch_case is PitchCase.POTENTIAL_CW
    assert near.accel_ub_mps2 < P70.a_c_mps2
    far_hill = TerrainSample(1.25, 0.0, R(-22))
    far = envelope(
        P70, flat(n=6, extra=[far_hill]), MotionState(v_mps=0.3, v_intended_mps=0.8), OPTS
    )
    assert far.v_ub_mps == P70.v_max_mps


def test_braking_respects_the_pitch_bound_in_between():
    """With h = 2.0 m flat ground only allows braking at ~1.23 m/s^2, so the stop before a hazard is gentler."""
    tall = VehicleParams(cg_height_m=2.0)
    brake = G * 0.7 / 4.0 - 0.05 * G  # a_lb on flat ground with the margin
    hazard = TerrainSample(0.35, R(40), 0.0)
    lim = envelope(tall, flat(n=1, step=0.1, extra=[hazard]), MotionState(v_mps=0.86), OPTS)
    assert lim.v_ub_mps == pytest.approx(stop_speed(0.25, brake, T))
    assert lim.v_ub_mps < stop_speed(0.25, 1.5, T)
    assert lim.accel_lb_mps2 == pytest.approx(-brake)


def test_unknown_terrain_ahead_stops_before_it():
    """Terrain never sensed 0.30 m ahead allows v = stop_speed(0.30 - 0.10)."""
    lim = envelope(P70, flat(n=1, step=0.1, unknown=0.3), MotionState(v_mps=0.5), OPTS)
    assert lim.v_ub_mps == pytest.approx(stop_speed(0.2, 1.5, T))
    assert lim.v_reason.constraint is Constraint.UNKNOWN


def test_stale_prediction_crawls_and_shrinks_the_horizon():
    """A 0.5 s old prediction is stale: crawl, and its distances shrink by v*age + a_c*age^2/2."""
    t = flat(n=3, unknown=1.0)
    lim = envelope(P70, t, MotionState(v_mps=0.1, terrain_age_s=0.5), OPTS)
    assert lim.v_ub_mps == OPTS.crawl_mps and lim.v_reason.constraint is Constraint.CRAWL
    no_crawl = LimitOptions(crawl_mps=1.0)  # to see the horizon shrink on its own
    older = envelope(P70, t, MotionState(v_mps=0.1, terrain_age_s=0.9), no_crawl)
    shift = 0.1 * 0.9 + 0.5 * 1.5 * 0.9**2
    assert older.v_ub_mps == pytest.approx(stop_speed(1.0 - shift - 0.1, 1.5, T))
    assert older.v_reason.constraint is Constraint.UNKNOWN


@pytest.mark.parametrize("status", [TerrainStatus.UNKNOWN, TerrainStatus.STALE])
def test_unknown_or_stale_status_crawls(status):
    """A prediction the MAS flags unknown or stale limits both directions to the crawl speed."""
    lim = envelope(P70, flat(status=status, behind=5.0), MotionState(), OPTS)
    assert lim.v_ub_mps == OPTS.crawl_mps and lim.v_lb_mps == -OPTS.crawl_mps


def test_no_prediction_or_fault_stops():
    """No prediction at all, or a sensor fault, allows no motion."""
    for t in (None, TerrainPrediction.unknown(TerrainStatus.FAULT)):
        lim = envelope(P70, t, MotionState(v_mps=0.3), OPTS)
        assert (lim.v_lb_mps, lim.v_ub_mps) == (0.0, 0.0)
        assert lim.v_reason.constraint is Constraint.TERRAIN_FAULT


def test_reverse_capped_unless_terrain_behind_known():
    """Nothing known behind: reverse at the cap; 2 m known: the full reverse speed."""
    blind = envelope(P70, flat(behind=0.0), MotionState(v_intended_mps=-0.4), OPTS)
    assert blind.v_lb_mps == -OPTS.reverse_cap_mps
    assert blind.v_rev_reason.constraint is Constraint.REVERSE_CAP
    known = envelope(P70, flat(behind=2.0), MotionState(v_intended_mps=-0.4), OPTS)
    assert known.v_lb_mps == -P70.v_rev_max_mps


def test_hazard_behind_caps_reverse_below_the_cap():
    """A no-go sample 0.15 m behind allows only stop_speed(0.05) in reverse, less than the cap."""
    behind = TerrainSample(-0.15, R(35), 0.0, SampleFlag.BEHIND)
    lim = envelope(P70, flat(extra=[behind], behind=1.0), MotionState(v_mps=-0.05), OPTS)
    assert lim.v_lb_mps == pytest.approx(-stop_speed(0.05, 1.5, T))
    assert lim.v_rev_reason.constraint is Constraint.HAZARD
    assert lim.v_ub_mps == P70.v_max_mps  # forward is unaffected


def test_reverse_flips_the_omega_interval():
    """On a left-up slope (roll 15) forward caps left turns (omega <= U/s), reverse caps right
    turns (omega >= -U/s): v < 0 flips the sign of v*omega."""
    vw_ub = -G * (math.sin(R(15)) - 0.24 / 0.7 * math.cos(R(15))) - 0.05 * G
    ahead = TerrainSample(0.3, R(15), 0.0)
    fwd = envelope(P70, flat(extra=[ahead]), MotionState(v_mps=0.3, v_intended_mps=0.3), OPTS)
    assert fwd.omega_ub_rad_s == pytest.approx(vw_ub / 0.86)
    assert fwd.omega_lb_rad_s == -W_MAX
    side = TerrainSample(-0.3, R(15), 0.0, SampleFlag.BEHIND)
    t = flat(extra=[side], behind=2.0)
    rev = envelope(P70, t, MotionState(v_mps=-0.3, v_intended_mps=-0.3), OPTS)
    assert rev.omega_lb_rad_s == pytest.approx(-vw_ub / 0.43)
    assert rev.omega_ub_rad_s == W_MAX


def test_direction_change_intersects_both_intervals():
    """While still rolling forward with reverse intended, omega obeys the forward and reverse bounds."""
    ahead = TerrainSample(0.3, R(12), 0.0)
    behind = TerrainSample(-0.3, R(-12), 0.0, SampleFlag.BEHIND)
    t = flat(n=1, extra=[ahead, behind], behind=2.0)
    fwd = envelope(P70, t, MotionState(v_mps=0.2, v_intended_mps=0.2), OPTS)
    rev = envelope(P70, t, MotionState(v_mps=-0.2, v_intended_mps=-0.2), OPTS)
    both = envelope(P70, t, MotionState(v_mps=0.2, v_intended_mps=-0.2), OPTS)
    assert both.omega_ub_rad_s <= min(fwd.omega_ub_rad_s, W_MAX)
    assert both.omega_ub_rad_s == pytest.approx(min(fwd.omega_ub_rad_s, rev.omega_ub_rad_s))


def test_live_cg_height_changes_the_limits():
    """Raising the CG from 0.25 to 0.70 m turns a free side slope (roll 15) into an omega limit."""
    t = flat(n=1, extra=[TerrainSample(0.4, R(15), 0.0)])
    low = envelope(P25, t, MotionState(v_mps=0.5), OPTS)
    high = envelope(P25.with_cg_height(0.70), t, MotionState(v_mps=0.5), OPTS)
    assert low.omega_ub_rad_s == W_MAX
    assert high.omega_ub_rad_s < W_MAX


def test_degraded_budget_lowers_speed_before_a_hazard():
    """A broken timing budget (T_a + RTT = 0.25 s) is stretched to 2 x 0.25 s of latency: the cap drops."""
    hazard = TerrainSample(0.30, R(35), 0.0)
    t = flat(n=1, extra=[hazard])
    ok = MotionState(v_mps=0.8, budget_s=0.25)
    bad = MotionState(v_mps=0.8, budget_s=0.25, degraded=True)
    assert effective_latency(OPTS, ok) == T
    assert effective_latency(OPTS, bad) == pytest.approx(0.5)
    v_ok = envelope(P70, t, ok, OPTS).v_ub_mps
    v_bad = envelope(P70, t, bad, OPTS).v_ub_mps
    assert v_ok == pytest.approx(stop_speed(0.20, 1.5, T))
    assert v_bad == pytest.approx(stop_speed(0.20, 1.5, 0.5)) and v_bad < v_ok


def test_stop_is_never_refused():
    """Even on a steep downhill (pitch 25: cannot brake at a_c) braking at min_brake stays allowed."""
    lim = envelope(P70, flat(), MotionState(v_mps=0.3, pitch_rad=R(25)), OPTS)
    assert lim.v_ub_mps == 0.0
    assert lim.accel_lb_mps2 <= -OPTS.min_brake_mps2


attitude = st.floats(min_value=-0.6, max_value=0.6)


@settings(max_examples=150, deadline=None)
@given(
    roll=attitude,
    pitch=attitude,
    v=st.floats(min_value=0.0, max_value=0.86),
    samples=st.lists(st.tuples(st.floats(0.0, 2.0), attitude, attitude), min_size=0, max_size=7),
)
def test_any_command_within_limits_is_safe_now(roll, pitch, v, samples):
    """Any (v, omega) the envelope allows and the vehicle can reach within one latency keeps the
    current attitude's margined eq 26/28 bounds, and the intervals are well formed."""
    t = TerrainPrediction(
        TerrainStatus.OK,
        tuple(TerrainSample(d, r, p) for d, r, p in samples),
        unknown_distance_m=2.5,
    )
    lim = envelope(P70, t, MotionState(v_mps=v, roll_rad=roll, pitch_rad=pitch), OPTS)
    assert lim.v_lb_mps <= 0.0 <= lim.v_ub_mps <= P70.v_max_mps
    assert -W_MAX <= lim.omega_lb_rad_s <= 0.0 <= lim.omega_ub_rad_s <= W_MAX
    assert lim.accel_lb_mps2 < 0.0 <= lim.accel_ub_mps2
    b = bounds_at(P70, roll, pitch, v)
    m = OPTS.margin_g * G
    if b.vw_ub - m < 0 or b.vw_lb + m > 0 or b.a_ub - m < 0 or b.a_lb + m > 0:
        assert lim.v_ub_mps == 0.0  # statically unstable here: stop (nothing else is safe)
        return
    reach = min(lim.v_ub_mps, v + P70.a_c_mps2 * OPTS.latency_s)
    for w in (lim.omega_lb_rad_s, lim.omega_ub_rad_s):
        assert b.vw_lb + m - 1e-9 <= reach * w <= b.vw_ub - m + 1e-9
    if lim.v_ub_mps > 0.0:
        assert b.a_lb + m - 1e-9 <= 0.0 <= b.a_ub - m + 1e-9  # holding speed here is safe


# The paper's tables on one attitude -----------------------------------------------------------


def test_paper_sample_is_nearest_d_tr_ahead():
    """paper mode evaluates the sample ahead nearest D_tr, never one behind."""
    t = flat(n=5, step=0.3, extra=[TerrainSample(-0.68, 0.0, 0.0, SampleFlag.BEHIND)])
    chosen = paper_sample(P70, t)
    assert chosen is not None and chosen.distance_m == pytest.approx(0.6)
    assert paper_sample(P70, None) is None


def test_paper_table2_actions():
    """Table 2 on the D_tr sample: downhill pitch 20 stops, uphill -25 holds v, flat is free."""
    down = table_limits(P70, TerrainSample(0.68, 0.0, R(20)), 0.5)
    assert down.v_ub_mps == 0.0 and down.v_reason.pitch_case is PitchCase.POTENTIAL_CCW
    up = table_limits(P70, TerrainSample(0.68, 0.0, R(-25)), 0.5)
    assert up.v_ub_mps == 0.5 and up.v_reason.constraint is Constraint.HOLD
    free = table_limits(P70, TerrainSample(0.68, 0.0, 0.0), 0.5)
    assert free.v_ub_mps == P70.v_max_mps
    assert table_limits(P70, None, 0.5).v_ub_mps == P70.v_max_mps


def test_paper_c1_leaves_an_empty_omega_interval():
    """Roll 35 at h 0.70 is C1: v_d = 0 and [max(w_lb, -w_max), min(w_ub, w_max)] is empty, as in eq 31-32."""
    lim = table_limits(P70, TerrainSample(0.68, R(35), 0.0), 0.3)
    assert lim.v_ub_mps == 0.0 and lim.v_reason.roll_region is RollRegion.C1
    assert lim.omega_lb_rad_s == -W_MAX
    assert math.degrees(lim.omega_ub_rad_s) == pytest.approx(-191.25, abs=0.01)


def test_paper_divisor_ignores_reverse():
    """The paper's eq 29 divisor is always positive: reversing does not flip the interval."""
    s = TerrainSample(0.68, R(20), R(10))
    assert table_limits(P70, s, -0.3).omega_ub_rad_s == table_limits(P70, s, 0.3).omega_ub_rad_s
