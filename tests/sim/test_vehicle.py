"""The vehicle simulation: motor model, kinematics and the resting pose on the terrain."""

import math

import numpy as np
import pytest

from sim.terrain_features import Ramp, SideSlope
from sim.vehicle import MotorModel, OffMapError, VehicleSim
from tests.sim.conftest import make_terrain
from vehicle import VehicleParams

P = VehicleParams()


def test_accelerates_at_the_limit_then_lags_to_the_command():
    """From rest a step command ramps at a_c, then settles exponentially without overshoot."""
    sim = VehicleSim(P, make_terrain(), MotorModel(tau_s=0.1))
    traj = sim.advance(0.6, 0.0, 100)
    a = traj.a_mps2
    assert a.max() == pytest.approx(P.a_c_mps2)
    assert (a <= P.a_c_mps2 + 1e-12).all() and (a >= 0).all()
    assert traj.v_mps[-1] == pytest.approx(0.6, abs=1e-3)
    assert (traj.v_mps <= 0.6 + 1e-12).all()
    # once within a_c * tau of the command the error decays with time constant tau
    v = traj.v_mps
    i = int(np.argmax(0.6 - v < P.a_c_mps2 * 0.1))
    e0, e1 = 0.6 - v[i], 0.6 - v[i + 10]
    assert e1 / e0 == pytest.approx(math.exp(-0.1 / 0.1), rel=0.06)


def test_straight_line_distance_and_circle():
    """At constant v the vehicle covers v*t; at constant (v, omega) it drives a circle of radius v/omega."""
    sim = VehicleSim(
        P,
        make_terrain(x=(-5, 5), y=(-5, 5)),
        MotorModel(tau_s=0.0, accel_limit_mps2=1e6, alpha_limit_dps2=1e6),
    )
    sim.advance(0.5, 0.0, 100)
    # the speed jumps to v within the first 10 ms step (midpoint rule: half a step lost)
    assert sim.state.x_m == pytest.approx(0.5 * (1.0 - 0.005), rel=1e-9)
    assert sim.state.y_m == pytest.approx(0.0)
    sim = VehicleSim(
        P,
        make_terrain(x=(-5, 5), y=(-5, 5)),
        MotorModel(tau_s=0.0, accel_limit_mps2=1e6, alpha_limit_dps2=1e6),
    )
    w = 0.5
    traj = sim.advance(0.5, w, 800)  # 8 s: more than half a turn
    r = np.hypot(traj.x_m, traj.y_m - 0.5 / w)  # circle centred at (0, v/omega): a left turn
    assert np.allclose(r, 0.5 / w, atol=2e-3)
    assert np.ptp(r[10:]) < 1e-5  # once at speed, a circle to integration accuracy
    assert traj.yaw_rad[-1] == pytest.approx(w * (8.0 - 0.005), rel=1e-9)


def test_command_is_clipped_to_the_vehicle():
    """Commands beyond v_max / omega_max are clipped; reverse is limited to v_rev_max."""
    sim = VehicleSim(P, make_terrain(x=(-5, 5), y=(-5, 5)))
    traj = sim.advance(5.0, 10.0, 300)
    assert traj.v_mps.max() == pytest.approx(P.v_max_mps, abs=1e-6)
    assert traj.omega_rad_s.max() == pytest.approx(P.omega_max_rad_s, abs=1e-6)
    sim = VehicleSim(P, make_terrain(x=(-5, 5), y=(-5, 5)))
    assert sim.advance(-5.0, 0.0, 300).v_mps.min() == pytest.approx(-P.v_rev_max_mps, abs=1e-6)


def test_pose_on_a_ramp_and_side_slope():
    """On a 15 deg ramp the vehicle pitches nose up by 15 deg; on a left-up side slope it rolls positive."""
    up = make_terrain((Ramp(start_m=(-3.0, 0.0), length_m=8.0, slope_deg=15.0),), x=(-2, 4))
    s = VehicleSim(P, up).state
    assert math.degrees(s.pitch_rad) == pytest.approx(-15.0, abs=1e-6)
    assert s.roll_rad == pytest.approx(0.0, abs=1e-9)
    side = make_terrain((SideSlope(start_m=(-5.0, 0.0), length_m=10.0, slope_deg=12.0),), x=(-2, 4))
    s = VehicleSim(P, side).state
    assert math.degrees(s.roll_rad) == pytest.approx(12.0, abs=1e-6)


def test_speed_is_along_the_ground():
    """Up a 20 deg ramp the horizontal progress is v*cos(20 deg)."""
    up = make_terrain((Ramp(start_m=(-3.0, 0.0), length_m=10.0, slope_deg=20.0),), x=(-2, 6))
    sim = VehicleSim(P, up, MotorModel(tau_s=0.0, accel_limit_mps2=1e6))
    sim.advance(0.5, 0.0, 200)
    along = 0.5 * (2.0 - 0.005)  # the first step ramps from rest
    assert sim.state.x_m == pytest.approx(along * math.cos(math.radians(20)), rel=1e-9)


def test_leaving_the_map_stops_the_trajectory():
    """Driving off the map ends the trajectory at the last state on it and flags off_map."""
    sim = VehicleSim(P, make_terrain(x=(-1, 2), y=(-1, 1)))
    traj = sim.advance(0.86, 0.0, 1000)
    assert traj.off_map and sim.off_map
    assert len(traj) < 1000
    assert sim.state.x_m + P.track_length_m / 2 <= 2.0 + 1e-9
    with pytest.raises(OffMapError):
        sim.advance(0.5, 0.0, 1)


def test_start_off_map_refused():
    """A start pose whose footprint is not on the map is refused with a clear error."""
    with pytest.raises(OffMapError, match="start"):
        VehicleSim(P, make_terrain(x=(-1, 1), y=(-1, 1)), x_m=0.9)


def test_truth_ahead_follows_the_terrain():
    """The attitude reported D_tr ahead is the resting attitude there (here on the ramp)."""
    up = make_terrain((Ramp(start_m=(1.0, 0.0), length_m=4.0, slope_deg=10.0),), x=(-2, 6))
    sim = VehicleSim(P, up, ahead_m=(0.5,))
    assert sim.ahead[0][1] == pytest.approx(0.0, abs=1e-9)  # footprint 0.15..0.85: still flat
    sim.advance(0.5, 0.0, 200)
    assert math.degrees(sim.ahead[0][1]) == pytest.approx(-10.0, abs=1e-6)


def test_pose_first_solve_is_bit_identical_to_the_pose_last_solve():
    """RestingSolver.solve_few (the simulator's layout) returns exactly solve_tracks' poses,
    balanced (flat and twisted) and unknown (NaN) poses included."""
    from vehicle.pose import RestingSolver, track_sample_offsets

    x = track_sample_offsets(P.track_length_m, 0.02)
    solver = RestingSolver(x, P.track_width_m / 2)
    rng = np.random.default_rng(7)
    for poses in (1, 3, 11):
        z = rng.normal(0.0, 0.03, (2, x.size, poses))
        z[:, :, 0] = 0.0  # flat: balanced
        if poses > 1:
            z[0, 0, 1], z[1, -1, 1] = 0.05, 0.05  # twisted: balanced on a diagonal
        if poses > 2:
            z[1, 5, 2] = np.nan  # unknown under one track
        ref = solver.solve_tracks(z)
        got = solver.solve_few(np.ascontiguousarray(z.transpose(2, 0, 1)))
        for name in ("roll_rad", "pitch_rad", "z_m", "slope_x", "slope_y"):
            np.testing.assert_array_equal(getattr(got, name), getattr(ref, name), err_msg=name)
    assert solver.solve_few(np.zeros((0, 2, x.size))).roll_rad.shape == (0,)


def test_standing_still_keeps_the_solved_resting_pose():
    """A vehicle that does not move keeps exactly the resting pose solved at its place (the
    solve is skipped), the look-ahead truth included."""
    terrain = make_terrain((SideSlope(start_m=(-1.0, 0.0), length_m=6.0, slope_deg=10.0),))
    sim = VehicleSim(P, terrain, x_m=1.0, ahead_m=(0.68,))
    before = sim.state
    traj = sim.advance(0.0, 0.0, 5)
    fresh = VehicleSim(P, terrain, x_m=1.0, ahead_m=(0.68,))
    assert (traj.roll_rad == fresh.state.roll_rad).all() and fresh.state.roll_rad > 0.1
    assert (traj.pitch_rad == fresh.state.pitch_rad).all()
    assert (traj.z_m == fresh.state.z_m).all()
    assert sim.ahead == fresh.ahead and sim.state.t_s == pytest.approx(before.t_s + 0.05)


def test_rest_is_bit_identical_to_separate_x_and_y_sampling():
    """The stacked (x, y) track-sample geometry gives exactly the resting poses of the two
    separate expressions x0 + off cos - lat sin and y0 + off sin + lat cos, off the map too."""
    terrain = make_terrain((Ramp(start_m=(0.5, -1.0), length_m=2.0, slope_deg=12.0),))
    sim = VehicleSim(P, terrain)
    off, lat = sim._offsets[None, None, :], sim._lat[None, :, None]
    x_min, x_max, y_min, y_max = terrain.extent_m
    rng = np.random.default_rng(4)
    for n in (1, 3, 8):
        for _ in range(30):
            poses = np.array(
                [
                    rng.uniform(x_min - 0.3, x_max + 0.3, n),
                    rng.uniform(y_min - 0.3, y_max + 0.3, n),
                    rng.uniform(-math.pi, math.pi, n),
                ]
            )
            c, s = np.cos(poses[2])[:, None, None], np.sin(poses[2])[:, None, None]
            px = poses[0][:, None, None] + off * c - lat * s
            py = poses[1][:, None, None] + off * s + lat * c
            want = sim._solver.solve_few(terrain.sample(px, py))
            got = sim._rest(poses)
            for g, w in zip(got, (want.roll_rad, want.pitch_rad, want.z_m), strict=True):
                assert g.tobytes() == w.tobytes()
