"""The supervisor's modes, stops, faults, ramp, timing budget and live CG height."""

import math
from dataclasses import replace

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rcs.supervisor import Intent, Measured, Mode, StopKind, Supervisor, SupervisorConfig, events
from vehicle import VehicleParams
from vehicle.inclinometer import AccelerationErrorFilter, acceleration_error, apparent_attitude
from vehicle.limits import Constraint, stop_speed
from vehicle.prediction import SampleFlag, TerrainPrediction, TerrainSample, TerrainStatus
from vehicle.stability import RollRegion

R = math.radians
P = VehicleParams()
T_S = 0.1
W_MAX = P.omega_max_rad_s


def ground(*extra: TerrainSample, unknown: float = 3.0, behind: float = 0.0) -> TerrainPrediction:
    """Flat ground every 0.2 m ahead plus ``extra`` samples (at most 8 in all)."""
    base = [TerrainSample(0.2 * (i + 1), 0.0, 0.0) for i in range(8 - len(extra))]
    samples = sorted([*base, *extra], key=lambda s: s.distance_m)
    return TerrainPrediction(
        TerrainStatus.OK, tuple(samples), unknown_distance_m=unknown, known_behind_m=behind
    )


def run(sup: Supervisor, n: int, intent: Intent, terrain, state=None, t0: float = 0.0):
    """Step ``n`` cycles at T_s with fixed inputs; return the decisions."""
    state = state or Measured()
    return [sup.step(t0 + T_S * (k + 1), intent, terrain, state) for k in range(n)]


def test_none_mode_passes_the_command_within_vehicle_limits():
    """none: V_cmd clipped to v_max/omega_max, ramped at a_c*T_s per cycle, never 'restricted'."""
    sup = Supervisor(Mode.NONE, P)
    ds = run(sup, 8, Intent(2.0, 5.0), ground(TerrainSample(0.3, R(40), 0.0)))
    assert [round(d.v_mps, 6) for d in ds[:3]] == [0.15, 0.3, 0.45]
    assert ds[-1].v_mps == P.v_max_mps and ds[-1].omega_rad_s == W_MAX
    assert not any(d.restricted for d in ds)
    assert ds[-1].v_d_mps == P.v_max_mps


def test_full_mode_stops_before_a_remembered_hazard():
    """full: a no-go sample at 0.35 m caps V_d at stop_speed(0.25); restricted, with the sample as reason."""
    hazard = TerrainSample(0.35, R(32), 0.0, SampleFlag.REMEMBERED)
    sup = Supervisor(Mode.FULL, P)
    ds = run(sup, 10, Intent(0.86, 0.0), ground(hazard), Measured(v_mps=0.3))
    d = ds[-1]
    assert d.v_d_mps == pytest.approx(stop_speed(0.25, 1.5, SupervisorConfig().latency_s))
    assert d.target_v_mps == d.v_d_mps and d.none_v_mps == 0.86
    assert d.restricted and d.reason.constraint is Constraint.HAZARD
    assert d.reason.sample is hazard and d.reason.roll_region is RollRegion.C1
    assert "hazard(static)" in d.describe() and "REMEMBERED" in d.describe()


def test_full_mode_omega_clip_is_the_closest_safe_motion():
    """A left-up slope ahead caps left turns: omega is clipped to omega_ub, v is untouched."""
    sup = Supervisor(Mode.FULL, P)
    d = run(sup, 1, Intent(0.3, W_MAX), ground(TerrainSample(0.3, R(14), 0.0)))[0]
    assert 0 < d.omega_ub_rad_s < W_MAX
    assert d.omega_rad_s == d.omega_ub_rad_s and d.target_v_mps == 0.3
    assert d.reason.constraint is Constraint.ROLL and d.restricted


def test_ramp_braking_respects_the_terrain_underfoot():
    """Standing on a steep downhill that is no-go, V_d falls at the allowed rate, not at a_c."""
    sup = Supervisor(Mode.FULL, P)
    flat = ground()
    run(sup, 10, Intent(0.6, 0.0), flat)
    before = sup.step(1.1, Intent(0.6, 0.0), flat, Measured(v_mps=0.6))
    down = sup.step(1.2, Intent(0.6, 0.0), flat, Measured(v_mps=0.6, pitch_rad=R(22)))
    assert down.v_d_mps == 0.0 and down.limits is not None
    brake = -down.limits.accel_lb_mps2
    assert brake < P.a_c_mps2
    assert down.v_mps == pytest.approx(before.v_mps - brake * T_S)


@pytest.mark.parametrize(
    ("intent", "kind"),
    [
        (Intent(0.5, 0.0, deadman=False), StopKind.DEADMAN),
        (Intent(0.5, 0.0, estop=True), StopKind.ESTOP),
        (Intent(0.5, 0.0, input_ok=False), StopKind.INPUT),
    ],
)
def test_operator_stops_command_zero_and_are_not_restrictions(intent, kind):
    """Deadman released, e-stop or a lost input device: command zero, stop kind set, not 'restricted'."""
    sup = Supervisor(Mode.FULL, P)
    run(sup, 5, Intent(0.5, 0.0), ground())
    d = sup.step(0.6, intent, ground(), Measured(v_mps=0.5))
    assert (d.v_mps, d.omega_rad_s) == (0.0, 0.0)
    assert d.stop is kind and not d.restricted
    assert d.describe().startswith("stop:")


def test_link_loss_and_terrain_silence_stop_with_an_alarm():
    """No live link, no prediction, or a prediction older than the timeout: zero and an alarm."""
    for mode in Mode:
        sup = Supervisor(mode, P)
        lost = sup.step(0.1, Intent(0.5, 0.0), ground(), Measured(link_ok=False))
        assert lost.stop is StopKind.LINK and "link" in lost.alarms
        none = sup.step(0.2, Intent(0.5, 0.0), None, Measured())
        old = sup.step(0.3, Intent(0.5, 0.0), ground(), Measured(terrain_age_s=0.6))
        for d in (none, old):
            assert d.stop is StopKind.WATCHDOG and d.v_mps == 0.0 and "watchdog" in d.alarms


BAD_INPUTS = [
    ("intended v NaN", Intent(math.nan, 0.0), ground(), Measured(), "intended.v_mps is NaN"),
    ("roll inf", Intent(0.3, 0.0), ground(), Measured(roll_rad=math.inf), "state.roll_rad"),
    ("pitch 95", Intent(0.3, 0.0), ground(), Measured(pitch_rad=R(95)), "state.pitch_rad"),
    ("cg 0", Intent(0.3, 0.0), ground(), Measured(cg_height_m=0.0), "state.cg_height_m"),
    ("v garbage", Intent(0.3, 0.0), ground(), Measured(v_mps=40.0), "state.v_mps"),
    ("age<0", Intent(0.3, 0.0), ground(), Measured(terrain_age_s=-1.0), "terrain_age_s"),
    (
        "sample NaN",
        Intent(0.3, 0.0),
        ground(TerrainSample(0.5, 0.0, math.nan)),
        Measured(),
        "terrain.samples[2].pitch_rad is NaN",
    ),
    (
        "unknown inf",
        Intent(0.3, 0.0),
        replace(ground(), unknown_distance_m=math.inf),
        Measured(),
        "terrain.unknown_distance_m is infinite",
    ),
    ("not a number", Intent("fast", 0.0), ground(), Measured(), "intended.v_mps is not a number"),  # type: ignore[arg-type]
]


@pytest.mark.parametrize(
    ("intent", "terrain", "state", "why"),
    [b[1:] for b in BAD_INPUTS],
    ids=[b[0] for b in BAD_INPUTS],
)
@pytest.mark.parametrize("mode", list(Mode))
def test_bad_input_is_a_fault_that_stops(mode, intent, terrain, state, why):
    """NaN, infinity, out-of-range or non-numeric input: command zero and 'fault: <what>', never a number."""
    sup = Supervisor(mode, P)
    run(sup, 3, Intent(0.3, 0.0), ground())
    d = sup.step(1.0, intent, terrain, state)
    assert (d.v_mps, d.omega_rad_s) == (0.0, 0.0)
    assert d.stop is StopKind.FAULT
    assert d.describe().startswith("fault: ") and why in d.describe()


def test_fault_latches_until_the_operator_returns_to_neutral():
    """After a fault good input alone does not restart; a neutral command re-arms."""
    sup = Supervisor(Mode.FULL, P)
    sup.step(0.1, Intent(0.3, 0.0), ground(), Measured(roll_rad=math.nan))
    again = sup.step(0.2, Intent(0.3, 0.0), ground(), Measured())
    assert again.stop is StopKind.FAULT and "latched" in again.fault
    neutral = sup.step(0.3, Intent(0.0, 0.0), ground(), Measured())
    assert neutral.stop is None and sup.fault is None
    moving = sup.step(0.4, Intent(0.3, 0.0), ground(), Measured())
    assert moving.v_mps == pytest.approx(0.15)


def test_time_going_backwards_is_a_fault():
    """A step with an earlier ``now`` than the last is a fault, not a negative ramp interval."""
    sup = Supervisor(Mode.NONE, P)
    sup.step(5.0, Intent(0.3, 0.0), ground(), Measured())
    d = sup.step(4.0, Intent(0.3, 0.0), ground(), Measured())
    assert d.stop is StopKind.FAULT and "before the previous step" in d.fault


def test_broken_timing_budget_degrades_then_recovers():
    """T_a + RTT >= T_s on three packets in a row: alarm and lower V_d before a hazard; ten good
    packets end it. Extra steps on the same packet (joystick events) do not count."""
    cfg = SupervisorConfig()
    hazard = ground(TerrainSample(0.3, R(35), 0.0))

    def packet() -> TerrainPrediction:
        return replace(hazard)  # a new packet with the same content

    sup = Supervisor(Mode.FULL, P, cfg)
    slow = Measured(v_mps=0.5, ta_s=0.09, rtt_s=0.02)
    fast = Measured(v_mps=0.5, ta_s=0.03, rtt_s=0.001)
    ok = sup.step(0.1, Intent(0.86, 0.0), packet(), fast)
    same = packet()
    for k in range(5):  # many steps, one packet
        assert not sup.step(0.11 + 0.01 * k, Intent(0.86, 0.0), same, slow).degraded
    ds = [sup.step(0.2 + 0.1 * k, Intent(0.86, 0.0), packet(), slow) for k in range(2)]
    assert [d.degraded for d in ds] == [False, True]
    assert "timing_budget" in ds[-1].alarms
    assert ds[-1].v_d_mps == pytest.approx(stop_speed(0.2, 1.5, 2.0 * 0.2))
    assert ds[-1].v_d_mps < ok.v_d_mps
    back = [sup.step(0.5 + 0.1 * k, Intent(0.86, 0.0), packet(), fast) for k in range(10)]
    assert back[-2].degraded and not back[-1].degraded


def test_live_cg_height_is_used():
    """The MAS's reported CG height replaces the configured one (a payload raised the CG)."""
    side = ground(TerrainSample(0.3, R(15), 0.0))
    low = Supervisor(Mode.FULL, P.with_cg_height(0.25))
    d_low = run(low, 1, Intent(0.3, W_MAX), side, Measured(v_mps=0.3))[0]
    d_high = run(low, 1, Intent(0.3, W_MAX), side, Measured(v_mps=0.3, cg_height_m=0.7), 1.0)[0]
    assert d_low.omega_ub_rad_s == W_MAX and d_low.cg_height_m == 0.25
    assert d_high.omega_ub_rad_s < W_MAX and d_high.cg_height_m == 0.7


def test_paper_mode_forces_a_turn_in_the_turning_only_region():
    """paper at roll 20 / pitch 10 (D_tr sample): drives on at v with omega <= -12.77 deg/s, as written."""
    sup = Supervisor(Mode.PAPER, P)
    d = run(sup, 1, Intent(0.5, 0.0), ground(TerrainSample(0.68, R(20), R(10))))[0]
    assert math.degrees(d.omega_rad_s) == pytest.approx(-12.77, abs=0.01)
    assert d.target_v_mps == 0.5 and d.restricted
    assert d.reason.roll_region is RollRegion.B1


def test_paper_mode_c1_stops_and_turns_hard_right():
    """paper in C1 (roll 35): v_d = 0 and the empty omega interval clips omega to -omega_max."""
    sup = Supervisor(Mode.PAPER, P)
    d = run(sup, 1, Intent(0.5, 0.0), ground(TerrainSample(0.68, R(35), 0.0)))[0]
    assert d.v_d_mps == 0.0 and d.target_v_mps == 0.0
    assert d.omega_rad_s == -W_MAX


def test_paper_mode_ignores_hazards_away_from_d_tr():
    """paper sees only the D_tr sample: a no-go sample at 0.3 m does not slow it, full stops for it."""
    t = ground(TerrainSample(0.3, R(35), 0.0))
    paper = run(Supervisor(Mode.PAPER, P), 1, Intent(0.5, 0.0), t)[0]
    full = run(Supervisor(Mode.FULL, P), 1, Intent(0.5, 0.0), t)[0]
    assert paper.v_d_mps == P.v_max_mps and full.v_d_mps < 0.7


def test_inclinometer_mode_uses_only_the_current_attitude():
    """inclinometer: blind to terrain ahead; on a left-up slope now it caps omega like Table 3."""
    t = ground(TerrainSample(0.3, R(35), 0.0))
    ahead = run(Supervisor(Mode.INCLINOMETER, P), 1, Intent(0.5, 0.0), t)[0]
    assert ahead.v_d_mps == P.v_max_mps and not ahead.restricted
    here = run(
        Supervisor(Mode.INCLINOMETER, P), 1, Intent(0.5, W_MAX), t, Measured(roll_rad=R(12))
    )[0]
    assert here.omega_ub_rad_s < W_MAX and here.restricted


def test_full_compensates_the_inclinometer_under_braking():
    """Braking at a_c on a 12 deg downhill reads ~20.3 deg; uncompensated that looks like no-go
    (cannot brake there), compensated it is the drivable 12 deg slope it is."""
    roll, pitch = apparent_attitude(0.0, R(12), -1.5, 0.0)
    assert math.degrees(pitch) == pytest.approx(20.25, abs=0.01)
    reading = Measured(v_mps=0.5, roll_rad=roll, pitch_rad=pitch, a_mps2=-1.5)
    slope = ground()
    on = run(Supervisor(Mode.FULL, P), 1, Intent(0.5, 0.0), slope, reading)[0]
    cfg = SupervisorConfig(compensate_inclinometer=False)
    off = run(Supervisor(Mode.FULL, P, cfg), 1, Intent(0.5, 0.0), slope, reading)[0]
    assert on.v_d_mps == P.v_max_mps
    assert off.v_d_mps == 0.0 and off.reason.nogo == "table2"


def test_full_removes_a_filtered_inclinometer_error_exactly():
    """With inclinometer_tau_s set, readings of the shared filtered sensor model give the same
    decisions as the true attitude uncompensated: the supervisor inverts that model."""
    tau = 0.5
    sensor = AccelerationErrorFilter(tau)
    on = Supervisor(Mode.FULL, P, SupervisorConfig(inclinometer_tau_s=tau))
    off = Supervisor(Mode.FULL, P, SupervisorConfig(compensate_inclinometer=False))
    slope = ground(TerrainSample(0.5, R(15), R(8)))
    for k in range(30):
        v, w, a = 0.6, (R(40) if 5 <= k < 15 else 0.0), (-1.5 if 10 <= k < 20 else 0.0)
        roll, pitch = R(10) * math.sin(0.3 * k), R(12) + R(3) * math.cos(0.2 * k)
        er, ep = sensor.step(T_S, acceleration_error(roll, pitch, a, v * w))
        now = T_S * (k + 1)
        intent = Intent(0.6, w)
        d_on = on.step(now, intent, slope, Measured(v, w, roll + er, pitch + ep, a))
        d_off = off.step(now, intent, slope, Measured(v, w, roll, pitch, a))
        assert d_on.limits is not None and d_off.limits is not None
        for got, want in zip(d_on.limits, d_off.limits, strict=True):
            if isinstance(want, float):
                assert got == pytest.approx(want, abs=1e-9)
        assert (d_on.v_mps, d_on.omega_rad_s) == pytest.approx((d_off.v_mps, d_off.omega_rad_s))


def test_reverse_is_capped_without_terrain_behind():
    """full: reversing with nothing known behind is held to the reverse cap; none goes to v_rev_max."""
    full = run(Supervisor(Mode.FULL, P), 6, Intent(-0.43, 0.0), ground(behind=0.0))[-1]
    none = run(Supervisor(Mode.NONE, P), 6, Intent(-0.43, 0.0), ground(behind=0.0))[-1]
    cap = SupervisorConfig().reverse_cap_mps
    assert full.v_mps == -cap and full.reason.constraint is Constraint.REVERSE_CAP
    assert none.v_mps == -P.v_rev_max_mps


finite = st.floats(allow_nan=True, allow_infinity=True, width=32)


@settings(max_examples=200, deadline=None)
@given(
    mode=st.sampled_from(list(Mode)),
    v=finite,
    w=finite,
    roll=finite,
    pitch=finite,
    vm=finite,
    d=finite,
    sr=finite,
    age=finite,
)
def test_never_raises_never_emits_non_finite(mode, v, w, roll, pitch, vm, d, sr, age):
    """Whatever the inputs, a step returns finite commands within the vehicle's limits."""
    sup = Supervisor(mode, P)
    t = ground(TerrainSample(d, sr, 0.0))
    out = sup.step(
        0.1, Intent(v, w), t, Measured(v_mps=vm, roll_rad=roll, pitch_rad=pitch, terrain_age_s=age)
    )
    assert math.isfinite(out.v_mps) and math.isfinite(out.omega_rad_s)
    assert -P.v_rev_max_mps <= out.v_mps <= P.v_max_mps
    assert -W_MAX <= out.omega_rad_s <= W_MAX


def test_events_report_changes_once():
    """events() reports a fault, stop or alarm when it starts and ends, not on every cycle."""
    sup = Supervisor(Mode.FULL, P)
    good = sup.step(0.1, Intent(0.3, 0.0), ground(), Measured())
    bad = sup.step(0.2, Intent(0.3, 0.0), ground(), Measured(roll_rad=math.nan))
    still = sup.step(0.3, Intent(0.3, 0.0), ground(), Measured(roll_rad=math.nan))
    back = sup.step(0.4, Intent(0.0, 0.0), ground(), Measured())
    assert events(good, bad) == [("error", "supervisor_fault", {"fault": "state.roll_rad is NaN"})]
    assert events(bad, still) == []
    assert events(still, back) == [("info", "supervisor_resumed", {"after": "fault"})]
    lost = sup.step(0.5, Intent(0.0, 0.0), None, Measured())
    names = [e[1] for e in events(back, lost)]
    assert names == ["supervisor_stop", "alarm_raised"]


def test_rcs_config_sections_load_and_reject_bad_values(tmp_path):
    """[supervisor], [joystick] and [haptics] load from TOML; a bad mode names the key."""
    from common.config import ConfigError
    from rcs.config import load_rcs_config

    f = tmp_path / "rcs.toml"
    f.write_text('[supervisor]\nmode = "paper"\nmargin_g = 0.1\n[haptics]\nbackend = "rumble"\n')
    cfg = load_rcs_config(f)
    assert cfg.supervisor.mode == "paper" and cfg.supervisor.margin_g == 0.1
    assert cfg.haptics.backend == "rumble" and cfg.joystick.v_axis == "ABS_Y"
    f.write_text('[supervisor]\nmode = "safe"\n')
    with pytest.raises(ConfigError, match=r"supervisor\.mode"):
        load_rcs_config(f)


def test_full_mode_speed_cut_keeps_the_operators_curvature():
    """full: when a limit cuts v, omega is cut in proportion, so the robot slows along the
    operator's arc instead of tightening it (a tighter arc leaves the camera's view)."""
    intent = Intent(0.8, R(20))
    sup = Supervisor(Mode.FULL, P)
    d = run(sup, 10, intent, ground(unknown=0.3), Measured(v_mps=0.3))[-1]
    assert 0.0 < d.target_v_mps < 0.8 and d.restricted
    assert d.omega_rad_s / d.target_v_mps == pytest.approx(intent.omega_rad_s / intent.v_mps)
    free = run(Supervisor(Mode.FULL, P), 10, intent, ground())[-1]
    assert free.target_v_mps == 0.8 and free.omega_rad_s == pytest.approx(R(20))


@pytest.mark.parametrize("mode", [Mode.NONE, Mode.INCLINOMETER])
def test_other_modes_keep_omega_under_a_speed_cut(mode):
    """Only full scales omega with a speed cut: none and inclinometer pass the operator's omega."""
    sup = Supervisor(mode, P)
    d = run(sup, 10, Intent(0.8, R(20)), ground(unknown=0.3), Measured(v_mps=0.3))[-1]
    assert d.omega_rad_s == pytest.approx(R(20))


def test_full_mode_turn_on_the_spot_keeps_its_omega():
    """A command slower than 5 cm/s is a turn on the spot: a stop before unknown ground keeps
    its omega (the pivot that looks around)."""
    sup = Supervisor(Mode.FULL, P)
    d = run(sup, 10, Intent(0.03, R(30)), ground(unknown=0.0))[-1]
    assert d.target_v_mps == 0.0 and d.omega_rad_s == pytest.approx(R(30))


def test_full_mode_stop_brakes_along_the_path_then_turns_on_the_spot():
    """An arc command cut to v = 0 turns nothing while the robot still moves (it brakes along
    the path); once it stands, the operator's omega turns it on the spot (new ground in view)."""
    intent = Intent(0.8, R(30))
    moving = run(Supervisor(Mode.FULL, P), 3, intent, ground(unknown=0.0), Measured(v_mps=0.4))
    assert all(d.target_v_mps == 0.0 and d.omega_rad_s == 0.0 for d in moving)
    standing = run(Supervisor(Mode.FULL, P), 3, intent, ground(unknown=0.0), Measured(v_mps=0.0))
    assert all(d.target_v_mps == 0.0 for d in standing)
    assert all(d.omega_rad_s == pytest.approx(R(30)) for d in standing)
