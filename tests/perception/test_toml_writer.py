"""The TOML emitter and the in-place [sensor_head] replacement used by `mas calibrate`."""

import math
import os
import stat
import tomllib

import pytest
from hypothesis import given
from hypothesis import strategies as st

from common.config import ConfigError, to_mapping
from mas.calibrate.config_update import plan_update, write_update
from mas.calibrate.toml_writer import (
    TomlWriteError,
    dumps_table,
    format_value,
    replace_section,
)
from mas.config import load_mas_config
from mas.perception.geometry import LaserPlane
from mas.perception.sensor_head import SensorHeadConfig

scalars = st.one_of(
    st.booleans(),
    st.integers(min_value=-(2**63), max_value=2**63 - 1),
    st.floats(allow_nan=False, allow_infinity=False),
    st.text(max_size=20),
)
values = st.recursive(scalars, lambda inner: st.lists(inner, max_size=4), max_leaves=10)
keys = st.text(min_size=1, max_size=12)
tables = st.recursive(
    st.dictionaries(keys, values, max_size=4),
    lambda inner: st.dictionaries(keys, st.one_of(values, inner), max_size=3),
    max_leaves=12,
)


@given(tables)
def test_emitted_tables_parse_back_to_the_same_values(table):
    """Any table of config value types survives dumps_table -> tomllib.loads unchanged."""
    text = dumps_table("root", table)
    assert tomllib.loads(text)["root"] == table if table else True


def test_float_formatting_round_trips_exactly():
    """Floats are written with repr precision, always as TOML floats."""
    for v in (0.1, 1e-05, 300.0, -0.9633264211763326, 1e22, 5e-324):
        assert tomllib.loads(f"x = {format_value(v)}")["x"] == v
        assert isinstance(tomllib.loads(f"x = {format_value(v)}")["x"], float)


def test_non_finite_values_are_refused():
    """NaN and infinities have no place in a config."""
    with pytest.raises(TomlWriteError, match="non-finite"):
        format_value(math.nan)


EXAMPLE = """# robot config
[vehicle]
cg_height_m = 0.70   # measured with the arm stowed

[sensor_head.intrinsics]
fx_px = 1.0

[sensor_head.laser]
offset_m = 0.5

# link settings below
[link]
listen = "0.0.0.0:47800"
"""


def test_replace_keeps_everything_else_byte_for_byte():
    """Other tables, comments and the comment introducing [link] are untouched."""
    block = dumps_table("sensor_head", {"laser": {"offset_m": 0.25}})
    out = replace_section(EXAMPLE, "sensor_head", block, "# sig", "# sig")
    assert "# robot config\n[vehicle]\ncg_height_m = 0.70   # measured with the arm stowed\n" in out
    assert "# link settings below\n[link]\nlisten" in out
    assert "fx_px" not in out and "offset_m = 0.25" in out
    parsed = tomllib.loads(out)
    assert parsed["sensor_head"] == {"laser": {"offset_m": 0.25}}
    assert parsed["link"] == {"listen": "0.0.0.0:47800"}


def test_replace_is_idempotent_and_signatures_do_not_pile_up():
    """Writing the same block twice gives the same text; one signature line."""
    block = dumps_table("sensor_head", {"laser": {"offset_m": 0.25}})
    once = replace_section(EXAMPLE, "sensor_head", block, "# sig on day 1", "# sig")
    twice = replace_section(once, "sensor_head", block, "# sig on day 2", "# sig")
    assert twice.count("# sig") == 1 and twice.replace("day 2", "day 1") == once


def test_missing_section_is_appended():
    """A file without the section gets it at the end."""
    out = replace_section("[vehicle]\nd_tr_m = 0.7\n", "sensor_head", "[sensor_head]\nx = 1\n")
    assert out == "[vehicle]\nd_tr_m = 0.7\n\n[sensor_head]\nx = 1\n"


def test_dotted_or_inline_definitions_are_refused():
    """A section given with dotted keys cannot be replaced by lines: refuse, do not corrupt."""
    text = "sensor_head.laser.offset_m = 0.3\n[vehicle]\nd_tr_m = 0.7\n"
    with pytest.raises(TomlWriteError, match="dotted keys or an inline table"):
        replace_section(text, "sensor_head", "[sensor_head.laser]\noffset_m = 0.2\n")


def test_update_writes_atomically_with_backup_and_change_list(tmp_path):
    """The file gets the new section, the old one is kept as F.bak, the mode is kept."""
    cfg = tmp_path / "mas.toml"
    cfg.write_text(EXAMPLE.replace("fx_px = 1.0", "fx_px = 310.0"))
    os.chmod(cfg, 0o640)
    new = SensorHeadConfig(laser=LaserPlane((0.0, 0.0, 1.0), 0.3))
    update = plan_update(cfg, new, "laser-plane")
    keys = {k for k, _, _ in update.changes}
    assert "laser.offset_m" in keys and "intrinsics.fx_px" in keys
    backup = write_update(update)
    assert backup is not None and backup == tmp_path / "mas.toml.bak"
    assert "fx_px = 310.0" in backup.read_text()
    assert stat.S_IMODE(cfg.stat().st_mode) == 0o640
    loaded = load_mas_config(cfg)
    assert loaded.sensor_head == new and loaded.vehicle.cg_height_m == 0.70
    assert "# link settings below" in cfg.read_text()


def test_update_creates_a_missing_file(tmp_path):
    """Calibrating into a new path creates a config holding only [sensor_head]."""
    cfg = tmp_path / "new.toml"
    update = plan_update(cfg, SensorHeadConfig(), "intrinsics")
    assert update.old_text is None and write_update(update) is None
    assert to_mapping(load_mas_config(cfg).sensor_head) == to_mapping(SensorHeadConfig())


def test_broken_config_is_reported_not_overwritten(tmp_path):
    """An invalid existing config is a ConfigError; the file stays as it was."""
    cfg = tmp_path / "bad.toml"
    cfg.write_text("[vehicle]\ncg_height_m = 'tall'\n")
    with pytest.raises(ConfigError, match="cg_height_m"):
        plan_update(cfg, SensorHeadConfig(), "intrinsics")
    assert cfg.read_text() == "[vehicle]\ncg_height_m = 'tall'\n"
