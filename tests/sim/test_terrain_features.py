"""The built-in terrain feature vocabulary builds the shapes it documents."""

import math

import numpy as np
import pytest

from common.config import ConfigError
from sim.terrain_features import (
    Bump,
    Ditch,
    Noise,
    Ramp,
    Rock,
    RockField,
    SideSlope,
    Step,
    parse_feature,
)
from tests.sim.conftest import make_terrain


def test_ramp_slope_and_plateau():
    """A 20 deg ramp rises at tan(20 deg) over its length, then stays at the top."""
    hm = make_terrain((Ramp(start_m=(1.0, 0.0), length_m=2.0, slope_deg=20.0),))
    z = hm.sample(np.array([0.5, 1.0, 2.0, 3.0, 5.0]), np.zeros(5))
    t = math.tan(math.radians(20))
    assert np.allclose(z, [0.0, 0.0, t, 2 * t, 2 * t], atol=1e-9)


def test_rounded_ramp_keeps_the_plane_and_the_rise():
    """round_m rounds foot and crest into arcs: the plane between and the total rise stay."""
    hm = make_terrain((Ramp(start_m=(1.0, 0.0), length_m=3.0, slope_deg=16.0, round_m=1.0),))
    t = math.tan(math.radians(16))
    x = np.array([0.4, 1.0, 1.6, 2.5, 3.4, 4.0, 5.0])
    z = hm.sample(x, np.zeros(x.size))
    # flat before the foot's arc, the plane between the arcs, the full rise after the crest's
    expected = [0.0, t / 8.0, 0.6 * t, 1.5 * t, 2.4 * t, 3.0 * t - t / 8.0, 3.0 * t]
    assert np.allclose(z, expected, atol=1e-6)  # at each kink the arc runs r/8 x slope off it
    slopes = np.diff(hm.sample(np.linspace(0.0, 5.0, 501), np.zeros(501))) / 0.01
    assert slopes.max() <= t + 1e-6  # never steeper than the plane


def test_ramp_rounding_longer_than_the_ramp_is_an_error():
    """round_m beyond length_m would merge the two arcs: an error naming round_m."""
    with pytest.raises(ConfigError, match="round_m"):
        parse_feature(
            {"kind": "ramp", "start_m": [0, 0], "length_m": 1, "slope_deg": 10, "round_m": 2},
            "f.toml",
            "terrain.feature[0]",
        )


def test_ramp_heading_turns_it():
    """A ramp heading +Y rises along +Y and not along X."""
    hm = make_terrain((Ramp(start_m=(0.0, 0.0), length_m=2.0, rise_m=0.5, heading_deg=90),))
    assert float(hm.sample(0.0, 1.0)) == pytest.approx(0.25)
    assert float(hm.sample(2.0, -1.0)) == pytest.approx(0.0)


def test_ramp_needs_exactly_one_of_slope_or_rise():
    """Giving both slope_deg and rise_m (or neither) is an error naming the key."""
    with pytest.raises(ConfigError, match="slope_deg"):
        parse_feature(
            {"kind": "ramp", "start_m": [0, 0], "length_m": 1, "slope_deg": 5, "rise_m": 1},
            "f.toml",
            "terrain.feature[0]",
        )


def test_side_slope_lifts_the_left():
    """A positive side slope is higher on the left of the heading, flat on the centre line."""
    hm = make_terrain((SideSlope(start_m=(0.0, 0.0), length_m=4.0, slope_deg=15.0),))
    t = math.tan(math.radians(15))
    assert float(hm.sample(2.0, 1.0)) == pytest.approx(t)
    assert float(hm.sample(2.0, -1.0)) == pytest.approx(-t)
    assert float(hm.sample(2.0, 0.0)) == pytest.approx(0.0)
    assert float(hm.sample(-1.5, 1.0)) == pytest.approx(0.0)  # before the transition


def test_step_ditch_bump_rock_dimensions():
    """Step height, ditch depth and width, bump and rock peaks are as specified."""
    step = make_terrain((Step(start_m=(1.0, 0.0), height_m=0.1),))
    assert float(step.sample(0.9, 0)) == 0.0 and float(step.sample(1.1, 0)) == pytest.approx(0.1)
    ditch = make_terrain((Ditch(start_m=(1.0, 0.0), width_m=1.0, depth_m=0.3, wall_deg=60),))
    assert float(ditch.sample(1.5, 0)) == pytest.approx(-0.3)
    assert float(ditch.sample(0.98, 0)) == 0.0 and float(ditch.sample(2.02, 0)) == 0.0
    bump = make_terrain((Bump(center_m=(2.0, 0.0), radius_m=1.0, height_m=0.2),))
    assert float(bump.sample(2.0, 0)) == pytest.approx(0.2)
    assert float(bump.sample(3.01, 0)) == pytest.approx(0.0)
    rock = make_terrain((Rock(center_m=(2.0, 0.5), radius_m=0.2, height_m=0.15),))
    assert float(rock.sample(2.0, 0.5)) == pytest.approx(0.15)
    assert float(rock.sample(2.0, 0.72)) == 0.0


def test_rock_field_is_seeded():
    """The same seed places the same rocks; another seed places others."""
    f = RockField(center_m=(2.0, 0.0), size_m=(2.0, 2.0), count=10, seed=3)
    a = make_terrain((f,)).heights_m
    b = make_terrain((f,)).heights_m
    c = make_terrain((RockField(center_m=(2.0, 0.0), size_m=(2.0, 2.0), count=10, seed=4),))
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c.heights_m)
    assert 0.03 <= a.max() <= 0.10


def test_noise_has_the_rms_asked_for():
    """Noise features have the requested RMS height."""
    hm = make_terrain((Noise(amplitude_m=0.02, wavelength_m=0.3, seed=1),))
    assert float(hm.heights_m.std()) == pytest.approx(0.02, rel=1e-6)


def test_unknown_kind_and_key_named():
    """A bad kind or a misspelt key gives an error naming terrain.feature[i] and the key."""
    with pytest.raises(ConfigError, match=r"terrain\.feature\[2\]\.kind"):
        parse_feature({"kind": "crater"}, "f.toml", "terrain.feature[2]")
    with pytest.raises(ConfigError, match=r"terrain\.feature\[0\]\.hieght_m.*height_m"):
        parse_feature(
            {"kind": "rock", "center_m": [0, 0], "radius_m": 0.1, "hieght_m": 0.1},
            "f.toml",
            "terrain.feature[0]",
        )
    with pytest.raises(ConfigError, match=r"terrain\.feature\[0\]\.height_m.*missing"):
        parse_feature(
            {"kind": "rock", "center_m": [0, 0], "radius_m": 0.1}, "f.toml", "terrain.feature[0]"
        )
