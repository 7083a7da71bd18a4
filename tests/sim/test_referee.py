"""The referee: eq 25/27 margins on the truth, tip onset ends the run with its kind."""

import math

import numpy as np
import pytest

from sim.referee import Referee
from sim.terrain_features import Ramp, SideSlope
from sim.vehicle import MotorModel, Trajectory, VehicleSim
from tests.sim.conftest import make_terrain
from vehicle import G, VehicleParams, margins

P = VehicleParams()


def test_flat_and_still_is_safe_with_the_static_margin():
    """Standing on flat ground the smallest margin is the roll one, (W/2)/h, and nothing tips."""
    sim = VehicleSim(P, make_terrain())
    ref = Referee(P)
    j = ref.judge(sim.advance(0.0, 0.0, 10))
    assert j.tip_index is None and not ref.turned_over
    assert ref.min_margin == pytest.approx(0.24 / 0.70)


def test_braking_on_a_steep_descent_pitches_forward():
    """Braking at a_c on a 21 deg descent with h = 0.7 is tip onset forward (a < a_lb)."""
    down = make_terrain((Ramp(start_m=(-3, 0), length_m=12, slope_deg=-21),), x=(-2, 8))
    sim = VehicleSim(P, down, MotorModel(tau_s=0.0))
    ref = Referee(P)
    assert ref.judge(sim.advance(0.6, 0.0, 50)).tip_index is None  # steady speed: survives
    j = ref.judge(sim.advance(0.0, 0.0, 30))
    assert j.tip_index is not None and j.tip_kind == "pitch_forward"
    assert ref.turnover_kind == "pitch_forward" and ref.min_margin < 0
    assert ref.turnover_t_s == pytest.approx(0.5 + 0.01 * (j.tip_index + 1))


def test_static_no_go_side_slope_rolls_right():
    """Standing across a 21 deg left-up side slope (beyond atan(W/2h)) already tips to the right."""
    side = make_terrain((SideSlope(start_m=(-5, 0), length_m=10, slope_deg=21),))
    sim = VehicleSim(P, side)
    j = Referee(P).judge(sim.advance(0.0, 0.0, 1))
    assert j.tip_kind == "roll_right"


def test_turning_uphill_on_a_side_slope_rolls_right_and_downhill_does_not():
    """On a 15 deg left-up slope a fast left turn tips right; the same turn to the right does not."""
    side = make_terrain(
        (SideSlope(start_m=(-8, 0), length_m=16, slope_deg=15),), x=(-4, 4), y=(-4, 4)
    )
    left = Referee(P)
    sim = VehicleSim(P, side)
    sim.advance(0.86, 0.0, 60)
    assert left.judge(sim.advance(0.86, math.radians(90), 40)).tip_kind == "roll_right"
    right = Referee(P)
    sim = VehicleSim(P, side)
    sim.advance(0.86, 0.0, 60)
    assert right.judge(sim.advance(0.86, -math.radians(90), 40)).tip_index is None


def test_margins_are_the_shared_model():
    """The worst margins reported equal vehicle.margins at the worst step."""
    sim = VehicleSim(P, make_terrain(), MotorModel(tau_s=0.0))
    traj = sim.advance(0.86, 0.5, 50)
    j = Referee(P).judge(traj)
    expect = min(
        margins(
            P,
            float(traj.roll_rad[i]),
            float(traj.pitch_rad[i]),
            float(traj.a_mps2[i]),
            float(traj.vw_mps2[i]),
        ).roll_right
        for i in range(len(traj))
    )
    assert j.worst.roll_right == pytest.approx(expect)
    assert j.worst.pitch_backward == pytest.approx((G * 0.5 - P.a_c_mps2) / G)


def test_judge_matches_vehicle_margins_bit_for_bit():
    """Over random trajectories the referee's worst margins, minimum, its time and the tip step
    and kind are exactly those of vehicle.margins evaluated step by step."""
    rng = np.random.default_rng(11)
    for trial in range(40):
        n = 12
        roll = rng.normal(0.0, 0.25, n)
        pitch = rng.normal(0.0, 0.25, n)
        a = rng.normal(0.0, 2.0, n)
        vw = rng.normal(0.0, 1.5, n)
        t = 0.01 * np.arange(1, n + 1, dtype=np.float64)
        zero = np.zeros(n)
        traj = Trajectory(t, zero, zero, zero, zero, roll, pitch, zero, zero, a, vw, 0.01, False)
        ref = Referee(P)
        got = ref.judge(traj)
        worst = [math.inf] * 4
        best, best_t, tip, kind = math.inf, None, None, None
        for i in range(n):
            m = margins(P, float(roll[i]), float(pitch[i]), float(a[i]), float(vw[i]))
            vals = (m.pitch_backward, m.pitch_forward, m.roll_right, m.roll_left)
            worst = [min(w, v) for w, v in zip(worst, vals, strict=True)]
            if m.minimum < best:
                best, best_t = m.minimum, float(t[i])
            if m.minimum < 0:
                tip, kind = i, m.worst_kind
                break
        w = got.worst
        assert [w.pitch_backward, w.pitch_forward, w.roll_right, w.roll_left] == worst, trial
        assert (ref.min_margin, ref.min_margin_t_s) == (best, best_t)
        assert (got.tip_index, got.tip_kind) == (tip, kind)
        assert ref.turnover_kind == kind
