"""The exact resting-pose solver against the bisection oracle, on both users' sample layouts.

The simulator samples its tracks every 2 cm and solves a few poses per step; the MAS terrain
model samples every 7 cm and solves ~27 poses per cycle. Both go through vehicle.pose.
"""

import math

import numpy as np
import pytest

from tests.vehicle.pose_oracle import bisection_resting_pose, lp_objective
from vehicle.pose import RestingSolver, resting_pose, track_sample_offsets

HW = 0.24
X_SIM = track_sample_offsets(0.70, 0.02)
X_TERRAIN = track_sample_offsets(0.70, 0.07)


@pytest.mark.parametrize("kind", ["random", "walk", "quantised", "block", "flat"])
def test_agrees_with_bisection(kind):
    """On random, rough, plateau-rich and flat profiles (2 cm samples) the poses agree to 1e-8."""
    x = X_SIM
    rng = np.random.default_rng(7)
    zl = rng.random((300, x.size)) * 0.1
    zr = rng.random((300, x.size)) * 0.1
    if kind == "walk":
        zl = np.cumsum(rng.normal(0, 0.01, zl.shape), axis=1)
        zr = zl + rng.normal(0, 0.01, zl.shape)
    elif kind == "quantised":
        zl, zr = np.round(zl, 2), np.round(zr, 1)
    elif kind == "block":
        zl = np.zeros_like(zl)
        zr = np.zeros_like(zr)
        zl[:, 5:20] = 0.1
    elif kind == "flat":
        zl = zr = np.full_like(zl, 0.3)
    a = RestingSolver(x, HW).solve(zl, zr)
    b = bisection_resting_pose(x, zl, zr, HW)
    for name in ("roll_rad", "pitch_rad", "z_m", "slope_x", "slope_y"):
        assert np.allclose(getattr(a, name), getattr(b, name), atol=1e-8), name


@pytest.mark.parametrize("kind", ["noise", "plane", "steps", "rock"])
def test_same_height_and_an_optimal_attitude(kind):
    """Same contact height always (7 cm samples); same attitude where the rest is unique, an
    equally low rest where the vehicle balances (the optimum is then an interval)."""
    x = X_TERRAIN
    rng = np.random.default_rng(1)
    n = 200
    zl = rng.random((n, x.size)) * 0.05
    zr = rng.random((n, x.size)) * 0.05
    if kind == "plane":
        tilt = rng.normal(0, 0.2, (n, 1))
        zl, zr = zl * 0.01 + tilt * x + 0.05, zr * 0.01 + tilt * x
    elif kind == "steps":
        zl, zr = np.round(zl * 20) / 200, np.round(zr * 20) / 200
    elif kind == "rock":
        zl = np.where(np.abs(x - rng.uniform(-0.3, 0.3, (n, 1))) < 0.05, 0.08, 0.0)
        zr = np.zeros_like(zl)
    ref = bisection_resting_pose(x, zl, zr, HW)
    got = RestingSolver(x, HW).solve(zl, zr)
    assert np.allclose(got.z_m, ref.z_m, atol=1e-9)
    same = np.isclose(got.pitch_rad, ref.pitch_rad, atol=1e-6) & np.isclose(
        got.roll_rad, ref.roll_rad, atol=1e-6
    )
    # where they differ both slopes must be optimal (a balanced rest)
    f_ref = lp_objective(x, zl, zr, ref.slope_x)
    f_got = lp_objective(x, zl, zr, got.slope_x)
    assert np.allclose(f_got[~same], f_ref[~same], atol=1e-9)
    if kind == "rock":  # a single block: one contact set, a unique rest
        assert same.all()
    assert same.mean() > 0.5


def test_balanced_rest_takes_the_top_of_the_interval():
    """Twisted ground (front-left and rear-right high): of the equally low rests the solver
    takes the largest slope dz/dx, the most nose-up one."""
    x = X_TERRAIN
    zl = np.where(x > 0.3, 0.05, 0.0)[None, :]  # front of the left track raised
    zr = np.where(x < -0.3, 0.05, 0.0)[None, :]  # rear of the right track raised
    got = RestingSolver(x, HW).solve(zl, zr)
    # the rest balances on the two raised ends at centre height 0.05; any slope that keeps
    # every other point below the contact plane is optimal, up to the one where the left
    # track's rear end (height 0 at x = -0.35) touches too: 0.05 - 0.35 a = 0.35 a
    top = 0.05 / 0.70
    assert float(got.z_m[0]) == pytest.approx(0.05, abs=1e-12)
    assert float(got.slope_x[0]) == pytest.approx(top, abs=1e-12)
    slopes = np.linspace(-top, top, 9)
    f = lp_objective(x, np.repeat(zl, 9, 0), np.repeat(zr, 9, 0), slopes)
    assert np.allclose(f, 0.10)  # the whole interval rests equally low


def test_both_layouts_give_one_answer():
    """solve((P, N), (P, N)) and the pose-axis-last solve_tracks((2, N, P)) agree exactly."""
    rng = np.random.default_rng(3)
    x = X_SIM
    zl = np.cumsum(rng.normal(0, 0.01, (17, x.size)), axis=1)
    zr = zl + rng.normal(0, 0.01, zl.shape)
    s = RestingSolver(x, HW)
    a = s.solve(zl, zr)
    b = s.solve_tracks(np.stack((zl.T, zr.T)))
    for name in ("roll_rad", "pitch_rad", "z_m", "slope_x", "slope_y"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


def test_repeated_calls_and_pose_counts_do_not_interfere():
    """Calls with different pose counts, on one solver or fresh ones, never leak one call into
    the next."""
    rng = np.random.default_rng(4)
    x = X_TERRAIN
    s = RestingSolver(x, HW)
    cases = [rng.random((2, x.size, p)) * 0.1 for p in (1, 5, 1, 30, 5)]
    first = [s.solve_tracks(z).z_m.copy() for z in cases]
    again = [RestingSolver(x, HW).solve_tracks(z).z_m for z in cases]
    for u, v in zip(first, again, strict=True):
        assert np.array_equal(u, v)


def test_many_poses_at_once_give_the_one_at_a_time_answers():
    """Many poses in one call (1 cm samples, more than solve_tracks_rocking takes) give exactly
    the results of solving each alone (the kernel solves pose by pose)."""
    rng = np.random.default_rng(6)
    x = track_sample_offsets(0.70, 0.01)
    z = np.cumsum(rng.normal(0, 0.005, (2, x.size, 130)), axis=1)
    s = RestingSolver(x, HW)
    assert s._chunk < 130
    many = s.solve_tracks(z)
    for i in (0, 51, 52, 53, 129):
        one = s.solve_tracks(z[:, :, i : i + 1])
        for name in ("roll_rad", "pitch_rad", "z_m", "slope_x", "slope_y"):
            assert getattr(many, name)[i] == getattr(one, name)[0], name
    assert many.pitch_rad.shape == (130,)
    with pytest.raises(ValueError, match="at most"):
        s.solve_tracks_rocking(z)


def test_plane_and_unknown():
    """A tilted plane gives its exact angles; a NaN height makes that pose unknown only."""
    x = X_SIM
    a, b = -math.tan(math.radians(12)), math.tan(math.radians(7))
    zl = np.stack([a * x + b * HW, np.full(x.size, np.nan)])
    zr = np.stack([a * x - b * HW, np.zeros(x.size)])
    p = RestingSolver(x, HW).solve(zl, zr)
    assert math.degrees(p.pitch_rad[0]) == pytest.approx(12, abs=1e-6)
    assert math.tan(p.roll_rad[0]) == pytest.approx(b / math.sqrt(1 + a * a), rel=1e-6)
    assert np.isnan(p.roll_rad[1]) and np.isnan(p.z_m[1])


def test_unknown_heights_give_unknown_pose():
    """A NaN under either track makes every field of that pose NaN, the others are unaffected."""
    x = X_TERRAIN
    zl = np.zeros((4, x.size))
    zr = np.zeros_like(zl)
    zl[1, 4] = np.nan
    zr[2, 0] = np.nan
    got = RestingSolver(x, HW).solve(zl, zr)
    for name in ("roll_rad", "pitch_rad", "z_m", "slope_x", "slope_y"):
        v = getattr(got, name)
        assert np.isnan(v[[1, 2]]).all() and np.isfinite(v[[0, 3]]).all(), name


def test_rock_under_left_track_is_positive_roll():
    """Handedness: the left track on a 10 cm block rolls left side up."""
    x = X_TERRAIN
    zl = np.full((1, x.size), 0.10)
    got = RestingSolver(x, HW).solve(zl, np.zeros_like(zl))
    assert float(got.roll_rad[0]) == pytest.approx(np.arctan(0.10 / 0.48), abs=1e-9)


def test_convenience_function_matches_the_solver():
    """resting_pose(x, zl, zr, hw) is the cached solver's answer, for any pose shape."""
    rng = np.random.default_rng(5)
    x = X_SIM
    zl = rng.random((3, 2, x.size)) * 0.1
    zr = rng.random((3, 2, x.size)) * 0.1
    got = resting_pose(x, zl, zr, HW)
    ref = RestingSolver(x, HW).solve(zl, zr)
    assert got.roll_rad.shape == (3, 2)
    assert np.array_equal(got.pitch_rad, ref.pitch_rad)
    assert np.array_equal(resting_pose(x, zl, zr, HW).z_m, ref.z_m)  # cached solver, same answer


@pytest.mark.parametrize("x", [np.array([-0.3, 0.0, 0.35]), np.array([-0.2, 0.0, 0.2, 0.4])])
def test_needs_uniform_centred_offsets(x):
    """Offsets that are not uniform and centred are refused (the algorithm relies on them)."""
    with pytest.raises(ValueError, match="evenly spaced"):
        RestingSolver(x, HW)
    with pytest.raises(ValueError, match="evenly spaced"):
        resting_pose(x, np.zeros(x.size), np.zeros(x.size), HW)


def test_needs_positive_half_width():
    """A non-positive half width is refused."""
    with pytest.raises(ValueError, match="half_width_m"):
        RestingSolver(X_SIM, 0.0)
