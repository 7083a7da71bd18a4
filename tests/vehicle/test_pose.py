"""Rigid-track resting pose on hand-made terrain."""

import math

import numpy as np
import pytest

from vehicle.pose import resting_pose, track_sample_offsets

X = track_sample_offsets(0.70, 0.02)
HW = 0.24


def test_flat_ground_is_level():
    """On flat ground the pose is level at ground height."""
    z = np.full(X.shape, 0.3)
    p = resting_pose(X, z, z, HW)
    assert float(p.roll_rad) == pytest.approx(0, abs=1e-7)
    assert float(p.pitch_rad) == pytest.approx(0, abs=1e-7)
    assert float(p.z_m) == pytest.approx(0.3)


def test_plane_gives_exact_angles():
    """On a tilted plane the pose is the plane's own roll and pitch, with the shared sign convention."""
    a, b = (
        -math.tan(math.radians(12)),
        math.tan(math.radians(7)),
    )  # falls forward, rises to the left
    zl = a * X + b * HW
    zr = a * X - b * HW
    p = resting_pose(X, zl, zr, HW)
    assert math.degrees(float(p.pitch_rad)) == pytest.approx(12, abs=1e-5)  # nose down
    assert float(p.roll_rad) > 0  # left up
    assert math.tan(float(p.roll_rad)) == pytest.approx(b / math.sqrt(1 + a * a), rel=1e-6)


def test_rock_under_left_track_rolls_left_side_up():
    """A block under the left track alone lifts the left side: positive roll, tracks on the highest points."""
    zl = np.where(np.abs(X) < 0.4, 0.10, 0.0)  # the whole left track on a 10 cm block
    zr = np.zeros_like(X)
    p = resting_pose(X, zl, zr, HW)
    assert math.degrees(float(p.roll_rad)) == pytest.approx(
        math.degrees(math.atan(0.10 / 0.48)), abs=1e-4
    )
    assert float(p.pitch_rad) == pytest.approx(0, abs=1e-6)


def test_bump_under_front_pitches_nose_up():
    """A bump under the front of both tracks raises the nose (negative pitch), resting on the bump and the rear."""
    z = np.where(X > 0.30, 0.05, 0.0)
    p = resting_pose(X, z, z, HW)
    assert float(p.pitch_rad) < 0
    # contact on the rear end (-0.35, 0) and the bump's nearest edge sample (0.31, 0.05)
    edge = X[X > 0.30][0]
    assert float(p.slope_x) == pytest.approx(0.05 / (edge + 0.35), rel=1e-6)


def test_not_a_plane_fit():
    """A narrow spike lifts the track on it: the pose rests on it rather than averaging it away."""
    z = np.zeros_like(X)
    spike = z.copy()
    spike[len(X) // 2] = 0.08  # under the centre of the left track
    p = resting_pose(X, spike, z, HW)
    assert float(p.z_m) == pytest.approx(0.04, abs=1e-6)  # centre halfway between 0.08 and 0
    assert float(p.roll_rad) > 0


def test_vectorised_and_unknown():
    """Many poses at once; a NaN height under a track makes that pose unknown (NaN), not flat."""
    z = np.zeros((3, 4, X.size))
    z[1, 2, 5] = np.nan
    p = resting_pose(X, z, z, HW)
    assert p.roll_rad.shape == (3, 4)
    assert np.isnan(p.roll_rad[1, 2]) and np.isfinite(p.roll_rad).sum() == 11


def test_shape_errors():
    """Mismatched shapes are refused."""
    with pytest.raises(ValueError):
        resting_pose(X, np.zeros(3), np.zeros(3), HW)
