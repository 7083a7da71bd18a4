"""The [sensor_head] section: defaults, validation, and intrinsics scaled to the frame size."""

import math

import numpy as np
import pytest

from common.config import ConfigError, from_mapping, to_mapping
from mas.config import MasConfig
from mas.perception.geometry import default_sensor_head
from mas.perception.sensor_head import SensorHeadConfig


def test_defaults_are_the_simulator_head():
    """Without a [sensor_head] section the MAS uses default_sensor_head()."""
    head = MasConfig().sensor_head.head()
    ref = default_sensor_head()
    assert head.intrinsics == ref.intrinsics and head.laser == ref.laser
    assert head.extrinsics == ref.extrinsics


def test_round_trip_through_a_mapping():
    """to_mapping then from_mapping gives the same section (what calibration writes back)."""
    cfg = SensorHeadConfig()
    again = from_mapping(SensorHeadConfig, to_mapping(cfg), prefix="sensor_head")
    assert again == cfg


def test_rotation_must_be_a_rotation():
    """A matrix that is not orthonormal with det +1 is refused, naming the key."""
    bad = to_mapping(SensorHeadConfig())
    bad["extrinsics"]["rotation"] = [[1, 0, 0], [0, 1, 0], [0, 0, -1]]  # a reflection
    with pytest.raises(ConfigError, match=r"sensor_head\.extrinsics\.rotation"):
        from_mapping(SensorHeadConfig, bad, prefix="sensor_head")


def test_laser_normal_must_be_nonzero():
    """A zero laser normal is refused with the calibration hint."""
    bad = to_mapping(SensorHeadConfig())
    bad["laser"]["normal"] = [0, 0, 0]
    with pytest.raises(ConfigError, match="normal"):
        from_mapping(SensorHeadConfig, bad, prefix="sensor_head")


def test_head_for_scales_the_intrinsics():
    """At 640x480 a 320x240 calibration is scaled: same rays through the same points."""
    cfg = SensorHeadConfig()
    small, big = cfg.head_for(320, 240), cfg.head_for(640, 480)
    assert big.intrinsics.fx_px == pytest.approx(2 * small.intrinsics.fx_px)
    p_small = small.triangulate(np.array([100.0]), np.array([150.0]))
    p_big = big.triangulate(np.array([200.5]), np.array([300.5]))  # the same physical point
    np.testing.assert_allclose(p_small, p_big, atol=1e-12)


def test_head_for_refuses_another_aspect_ratio():
    """Frames with another aspect ratio need a new calibration, not a scaling."""
    with pytest.raises(ValueError, match="aspect ratio"):
        SensorHeadConfig().head_for(640, 360)


def test_paper_style_mount_is_a_valid_rotation():
    """Eq 6's rotation (a tilt about Y_b) passes the rotation check at any angle."""
    from mas.perception.geometry import Extrinsics

    for deg in (0.0, 20.0, 34.0, 60.0):
        SensorHeadConfig(extrinsics=Extrinsics.from_paper(math.radians(deg), 0.2, 0.5))
