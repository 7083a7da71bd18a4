"""The exact resting-pose solver agrees with vehicle.pose.resting_pose (the shared reference)."""

import numpy as np
import numpy.typing as npt
import pytest

from mas.terrain.resting import RestingSolver
from vehicle.pose import resting_pose, track_sample_offsets

FloatArray = npt.NDArray[np.float64]
X = track_sample_offsets(0.70, 0.07)
HW = 0.24
SOLVER = RestingSolver(X)


def _objective(zl: FloatArray, zr: FloatArray, slope: FloatArray) -> FloatArray:
    """The LP value: contact height sum for a given slope (lower is a better rest)."""
    out: FloatArray = np.max(zl - slope[:, None] * X, axis=1) + np.max(
        zr - slope[:, None] * X, axis=1
    )
    return out


@pytest.mark.parametrize("kind", ["noise", "plane", "steps", "rock"])
def test_same_height_and_an_optimal_attitude(kind):
    """Same contact height always; same attitude where the rest is unique, an equally low
    rest where the vehicle balances (the optimum is then an interval)."""
    rng = np.random.default_rng(1)
    n = 200
    zl = rng.random((n, X.size)) * 0.05
    zr = rng.random((n, X.size)) * 0.05
    if kind == "plane":
        tilt = rng.normal(0, 0.2, (n, 1))
        zl, zr = zl * 0.01 + tilt * X + 0.05, zr * 0.01 + tilt * X
    elif kind == "steps":
        zl, zr = np.round(zl * 20) / 200, np.round(zr * 20) / 200
    elif kind == "rock":
        zl = np.where(np.abs(X - rng.uniform(-0.3, 0.3, (n, 1))) < 0.05, 0.08, 0.0)
        zr = np.zeros_like(zl)
    ref = resting_pose(X, zl, zr, HW)
    got = SOLVER.resting_pose(zl, zr, HW)
    assert np.allclose(got.z_m, ref.z_m, atol=1e-9)
    same = np.isclose(got.pitch_rad, ref.pitch_rad, atol=1e-6) & np.isclose(
        got.roll_rad, ref.roll_rad, atol=1e-6
    )
    # where they differ both slopes must be optimal (a balanced rest)
    f_ref = _objective(zl, zr, ref.slope_x)
    f_got = _objective(zl, zr, got.slope_x)
    assert np.allclose(f_got[~same], f_ref[~same], atol=1e-9)
    if kind == "rock":  # a single block: one contact set, a unique rest
        assert same.all()
    assert same.mean() > 0.5


def test_unknown_heights_give_unknown_pose():
    """A NaN under a track makes that pose NaN, the others are unaffected."""
    zl = np.zeros((3, X.size))
    zl[1, 4] = np.nan
    got = SOLVER.resting_pose(zl, np.zeros_like(zl), HW)
    assert np.isnan(got.roll_rad[1]) and np.isfinite(got.roll_rad[[0, 2]]).all()


def test_rock_under_left_track_is_positive_roll():
    """Handedness: the left track on a 10 cm block rolls left side up."""
    zl = np.full((1, X.size), 0.10)
    got = SOLVER.resting_pose(zl, np.zeros_like(zl), HW)
    assert float(got.roll_rad[0]) == pytest.approx(np.arctan(0.10 / 0.48), abs=1e-9)


def test_needs_even_centred_samples():
    """Uneven sample positions are refused."""
    with pytest.raises(ValueError):
        RestingSolver(np.array([-0.3, 0.0, 0.35]))
