"""Config loading: typed values, and one actionable message for every kind of mistake."""

from dataclasses import dataclass, field
from typing import Literal

import pytest

from common.config import ConfigError, from_mapping, load_config, to_mapping
from mas.config import MasConfig
from rcs.config import RcsConfig


@dataclass(frozen=True)
class Inner:
    speed_mps: float = field(default=1.0, metadata={"gt": 0, "le": 5, "help": "top speed"})
    mode: Literal["a", "b"] = "a"


@dataclass(frozen=True)
class Outer:
    inner: Inner = field(default_factory=Inner)
    name: str = "x"
    count: int = 1
    pair_m: tuple[float, float] = (0.0, 0.0)


def test_defaults_and_values():
    """Missing keys take defaults; given keys are converted to their types."""
    cfg = from_mapping(Outer, {"inner": {"speed_mps": 2}, "pair_m": [1, 2.5]})
    assert cfg.inner.speed_mps == 2.0 and isinstance(cfg.inner.speed_mps, float)
    assert cfg.pair_m == (1.0, 2.5) and cfg.count == 1


@pytest.mark.parametrize(
    ("data", "key", "words"),
    [
        ({"inner": {"speed_mps": -1}}, "inner.speed_mps", "> 0"),
        ({"inner": {"speed_mps": "fast"}}, "inner.speed_mps", "expected a number"),
        ({"inner": {"speed_mps": True}}, "inner.speed_mps", "expected a number"),
        ({"inner": {"speed_mps": float("nan")}}, "inner.speed_mps", "finite"),
        ({"inner": {"mode": "c"}}, "inner.mode", "one of"),
        ({"inner": {"sped_mps": 1}}, "inner.sped_mps", "did you mean 'inner.speed_mps'"),
        ({"count": 1.5}, "count", "whole number"),
        ({"pair_m": [1]}, "pair_m", "2 values"),
        ({"inner": 3}, "inner", "expected a table"),
    ],
)
def test_errors_name_key_and_fix(data, key, words):
    """Each bad value gives a ConfigError naming the file, the dotted key, the expectation and a fix."""
    with pytest.raises(ConfigError) as e:
        from_mapping(Outer, data, source="robot.toml")
    msg = str(e.value)
    assert msg.startswith(f"robot.toml: key '{key}'")
    assert words in msg and "Fix:" in msg


def test_file_errors(tmp_path):
    """Missing files and broken TOML name the file and say how to fix it."""
    with pytest.raises(ConfigError, match="file not found"):
        load_config(Outer, tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[inner\nspeed_mps = 1\n")
    with pytest.raises(ConfigError, match=r"bad\.toml: is not valid TOML"):
        load_config(Outer, bad)


def test_cross_field_errors_from_post_init(tmp_path):
    """A vehicle parameter refused by its own __post_init__ still names the full key."""
    f = tmp_path / "mas.toml"
    f.write_text("[vehicle]\ncg_height_m = 0.0\n")
    with pytest.raises(ConfigError, match=r"key 'vehicle.cg_height_m'"):
        load_config(MasConfig, f)


def test_round_trip_daemon_configs():
    """Both daemon configs survive to_mapping -> from_mapping unchanged."""
    for cls in (MasConfig, RcsConfig):
        cfg = cls()
        assert from_mapping(cls, to_mapping(cfg)) == cfg
