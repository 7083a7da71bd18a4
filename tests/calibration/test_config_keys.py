"""Key-level config updates (mount, time offset): values change, comments and every other line
stay, the write is atomic with a backup, and layouts that cannot be edited by lines are refused."""

import tomllib
from pathlib import Path

import pytest

from common.config import ConfigError
from mas.calibrate.config_update import plan_key_update, write_update
from mas.calibrate.toml_writer import TomlWriteError, set_keys

TEXT = """# robot
[inclinometer]
port = "/dev/ttyUSB0#1"   # a '#' inside the string is not a comment

[inclinometer.mount]      # device axes
roll_deg = 0.0            # tilt
yaw_deg = 180.0           # facing backwards

[terrain]
mode = "full"
"""


def test_values_change_and_comments_stay():
    """Edited lines keep their trailing comments; missing keys are added inside the table."""
    out = set_keys(TEXT, "inclinometer.mount", {"roll_deg": 1.25, "pitch_deg": -0.5})
    assert "roll_deg = 1.25            # tilt\n" in out
    assert 'port = "/dev/ttyUSB0#1"   # a' in out and "yaw_deg = 180.0           # facing" in out
    data = tomllib.loads(out)
    assert data["inclinometer"]["mount"] == {"roll_deg": 1.25, "yaw_deg": 180.0, "pitch_deg": -0.5}
    assert data["terrain"] == {"mode": "full"}
    assert out.index("pitch_deg") < out.index("[terrain]")


def test_a_missing_table_is_appended():
    """A file without the table gets it at the end, everything before unchanged."""
    out = set_keys(TEXT, "sensor_sync", {"imu_delay_s": 0.021}, "# written by test")
    assert out.startswith(TEXT) and out.endswith(
        "# written by test\n[sensor_sync]\nimu_delay_s = 0.021\n"
    )


def test_signature_lines_do_not_pile_up():
    """Re-running replaces the marker comment above the table instead of adding another."""
    once = set_keys(TEXT, "inclinometer.mount", {"roll_deg": 1.0}, "# [m] by run 1", "# [m] by")
    twice = set_keys(once, "inclinometer.mount", {"roll_deg": 2.0}, "# [m] by run 2", "# [m] by")
    assert "run 1" not in twice and twice.count("# [m] by") == 1


def test_dotted_keys_are_refused():
    """A table written with dotted keys cannot be edited by lines: an error, not a wrong file."""
    with pytest.raises(TomlWriteError):
        set_keys("inclinometer.mount.roll_deg = 1.0\n", "inclinometer.mount", {"roll_deg": 2.0})


def test_plan_and_write_keep_a_backup_and_list_changes(tmp_path: Path):
    """The change list names old and new values; the old file becomes F.bak; mode is kept."""
    cfg = tmp_path / "mas.toml"
    cfg.write_text(TEXT)
    cfg.chmod(0o640)
    update = plan_key_update(cfg, "inclinometer.mount", {"roll_deg": 0.75}, "level")
    assert update.changes == [("roll_deg", 0.0, 0.75)]
    assert write_update(update) == tmp_path / "mas.toml.bak"
    assert (tmp_path / "mas.toml.bak").read_text() == TEXT
    assert (cfg.stat().st_mode & 0o777) == 0o640
    assert "# [inclinometer.mount] written by `mas calibrate level` on" in cfg.read_text()


def test_invalid_values_are_refused_before_writing(tmp_path: Path):
    """A value the config schema rejects (mount pitch over 90 deg) is a ConfigError; no write."""
    cfg = tmp_path / "mas.toml"
    cfg.write_text(TEXT)
    with pytest.raises(ConfigError, match=r"inclinometer\.mount"):
        plan_key_update(cfg, "inclinometer.mount", {"pitch_deg": 120.0}, "level")
    assert cfg.read_text() == TEXT
