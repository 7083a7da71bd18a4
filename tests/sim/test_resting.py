"""The one-shot resting-pose solver gives the same pose as vehicle.pose.resting_pose."""

import math

import numpy as np
import pytest

from sim.resting import RestingSolver
from vehicle.pose import resting_pose, track_sample_offsets

X = track_sample_offsets(0.70, 0.02)
HW = 0.24


@pytest.mark.parametrize("kind", ["random", "walk", "quantised", "block", "flat"])
def test_agrees_with_bisection(kind):
    """On random, rough, plateau-rich and flat profiles the poses agree to 1e-8."""
    rng = np.random.default_rng(7)
    zl = rng.random((300, X.size)) * 0.1
    zr = rng.random((300, X.size)) * 0.1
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
    a = RestingSolver(X, HW).solve(zl, zr)
    b = resting_pose(X, zl, zr, HW)
    for name in ("roll_rad", "pitch_rad", "z_m", "slope_x", "slope_y"):
        assert np.allclose(getattr(a, name), getattr(b, name), atol=1e-8), name


def test_plane_and_unknown():
    """A tilted plane gives its exact angles; a NaN height makes that pose unknown only."""
    a, b = -math.tan(math.radians(12)), math.tan(math.radians(7))
    zl = np.stack([a * X + b * HW, np.full(X.size, np.nan)])
    zr = np.stack([a * X - b * HW, np.zeros(X.size)])
    p = RestingSolver(X, HW).solve(zl, zr)
    assert math.degrees(p.pitch_rad[0]) == pytest.approx(12, abs=1e-6)
    assert math.tan(p.roll_rad[0]) == pytest.approx(b / math.sqrt(1 + a * a), rel=1e-6)
    assert np.isnan(p.roll_rad[1]) and np.isnan(p.z_m[1])


def test_needs_uniform_centred_offsets():
    """Offsets that are not uniform and centred are refused (the algorithm relies on them)."""
    with pytest.raises(ValueError):
        RestingSolver(np.array([-0.3, 0.0, 0.35]), HW)
