"""The [terrain] and [inclinometer] sections: defaults, and one actionable error per mistake."""

import pytest

from common.config import ConfigError, from_mapping
from mas.config import MasConfig


def test_defaults_are_full_mode_and_a_gx1():
    """Out of the box: full terrain mode, a 3DM-GX1 at 38400 baud, compensation on."""
    cfg = MasConfig()
    assert cfg.terrain.mode == "full"
    assert cfg.inclinometer.protocol == "gx1" and cfg.inclinometer.baud == 38400
    assert cfg.inclinometer.compensate_acceleration


def test_corridor_longer_than_the_window_names_the_key():
    """A corridor that does not fit the grid window is reported against terrain.max_ahead_m."""
    with pytest.raises(ConfigError) as e:
        from_mapping(MasConfig, {"terrain": {"max_ahead_m": 3.0}}, source="mas.toml")
    assert "terrain.max_ahead_m" in str(e.value) and "window_m" in str(e.value)


def test_polled_mip_names_the_key():
    """protocol = mip with mode = polled is refused with the fix."""
    with pytest.raises(ConfigError) as e:
        from_mapping(
            MasConfig, {"inclinometer": {"protocol": "mip", "mode": "polled"}}, source="mas.toml"
        )
    assert "inclinometer.mode" in str(e.value) and "continuous" in str(e.value)


def test_mount_angles_are_range_checked():
    """A mount pitch of 120 degrees is out of range."""
    with pytest.raises(ConfigError, match=r"inclinometer\.mount\.pitch_deg"):
        from_mapping(MasConfig, {"inclinometer": {"mount": {"pitch_deg": 120}}})
