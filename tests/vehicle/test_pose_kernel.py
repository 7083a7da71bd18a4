"""The compiled resting-pose kernel against the numpy formulation it replaced.

Equal to ~1e-12, not always bit for bit: libm's atan/atan2/hypot and numpy's matrix product may
round the last bit differently from numpy's own loops; the contact heights and slopes, which are
the same additions and products in the same order, come out identical.
"""

import numpy as np
import pytest

from tests.vehicle.pose_reference import reference_poses
from vehicle.pose import FloatArray, RestingPose, RestingSolver, track_sample_offsets

HW = 0.24
FIELDS = ("roll_rad", "pitch_rad", "z_m", "slope_x", "slope_y")


def _profiles(rng: np.random.Generator, n: int, p: int, kind: str) -> FloatArray:
    """Heights (2, N, P) of one kind: rough noise, random walks, quantised steps, twisted
    ground (balanced rests), with NaN holes."""
    if kind == "noise":
        z = rng.random((2, n, p)) * 0.1
    elif kind == "walk":
        z = np.cumsum(rng.normal(0, 0.01, (2, n, p)), axis=1)
    elif kind == "steps":
        z = np.round(rng.random((2, n, p)) * 4) / 40
    else:  # twisted: front-left and rear-right raised, some noise
        x = np.linspace(-1, 1, n)[:, None]
        z = np.stack((np.where(x > 0.8, 0.05, 0.0), np.where(x < -0.8, 0.05, 0.0)))
        z = z + np.round(rng.random((2, n, p)) * 2) * 0.01
    z[rng.random(z.shape) < 0.01] = np.nan
    return z


def _assert_close(
    got: RestingPose, want: tuple[FloatArray, ...], exact: tuple[str, ...] = ("z_m", "slope_x")
) -> None:
    for name, w in zip(FIELDS, want, strict=True):
        g = getattr(got, name)
        assert np.array_equal(np.isnan(g), np.isnan(w)), name
        assert np.allclose(g, w, rtol=0, atol=1e-12, equal_nan=True), name
        if name in exact:
            assert np.array_equal(g, w, equal_nan=True), name


@pytest.mark.parametrize("spacing", [0.02, 0.07])
@pytest.mark.parametrize("kind", ["noise", "walk", "steps", "twisted"])
def test_kernel_matches_the_numpy_reference(spacing, kind):
    """Every layout (solve, solve_tracks, solve_few, solve_tracks_rocking) gives the numpy
    reference's poses and rocking ends, NaN where a height is unknown, on both users' sample
    spacings."""
    rng = np.random.default_rng(11)
    x = track_sample_offsets(0.70, spacing)
    z = _profiles(rng, x.size, 40, kind)
    unknown = np.isnan(z).any(axis=(0, 1))
    assert unknown.any() and not unknown.all()
    s = RestingSolver(x, HW)
    hi, lo = reference_poses(x, HW, z)
    _assert_close(s.solve_tracks(z), hi)
    _assert_close(s.solve_few(np.ascontiguousarray(z.transpose(2, 0, 1))), hi)
    _assert_close(s.solve(z[0].T, z[1].T), hi)
    got_hi, got_lo = s.solve_tracks_rocking(z)
    _assert_close(got_hi, hi)
    assert (got_lo is None) == (lo is None)
    if got_lo is not None and lo is not None:
        _assert_close(got_lo, lo)
    if kind == "twisted":
        assert lo is not None and not np.allclose(lo[3], hi[3], equal_nan=True)


def test_strided_inputs_are_accepted():
    """A non-contiguous view gives the answer of its contiguous copy."""
    rng = np.random.default_rng(2)
    x = track_sample_offsets(0.70, 0.07)
    s = RestingSolver(x, HW)
    big = np.cumsum(rng.normal(0, 0.01, (2, x.size, 20)), axis=1)
    view = big[:, :, ::3]
    want = s.solve_tracks(np.ascontiguousarray(view))
    got = s.solve_tracks(view)
    for name in FIELDS:
        assert np.array_equal(getattr(got, name), getattr(want, name)), name


def test_no_poses():
    """Zero poses give empty results in every layout."""
    x = track_sample_offsets(0.70, 0.02)
    s = RestingSolver(x, HW)
    assert s.solve_few(np.zeros((0, 2, x.size))).roll_rad.shape == (0,)
    hi, lo = s.solve_tracks_rocking(np.zeros((2, x.size, 0)))
    assert hi.z_m.shape == (0,) and lo is None
