"""The [envelope] config section: defaults, validation, the deploy example."""

from pathlib import Path

import pytest

from common.config import ConfigError, from_mapping, load_config
from mas.config import MasConfig, load_mas_config
from mas.safety import CutoffConfig, EnvelopeConfig
from vehicle.limits import LimitOptions

DEPLOY = Path(__file__).resolve().parents[2] / "deploy"


def test_defaults_are_looser_than_the_rcs_supervisor():
    """The envelope's margins are at most the RCS full supervisor's defaults, so a correct RCS
    stays inside; its latency still covers the grace plus the motors' response."""
    env, rcs = EnvelopeConfig(), LimitOptions()
    assert env.margin_g <= rcs.margin_g
    assert env.stop_margin_m <= rcs.stop_margin_m and env.unknown_margin_m <= rcs.unknown_margin_m
    assert env.latency_s >= env.grace_s + 0.05
    opts = env.limit_options()
    assert (opts.margin_g, opts.latency_s, opts.stop_margin_m) == (0.02, 0.2, 0.05)


def test_deploy_example_spells_out_the_defaults():
    """deploy/mas.example.toml has the [envelope] section with the built-in defaults."""
    cfg = load_mas_config(DEPLOY / "mas.example.toml")
    assert cfg.envelope == EnvelopeConfig()
    assert cfg.envelope.cutoff == CutoffConfig()


def test_grace_must_be_shorter_than_latency(tmp_path):
    """grace_s >= latency_s is refused with the key and the fix."""
    p = tmp_path / "mas.toml"
    p.write_text("[envelope]\ngrace_s = 0.3\nlatency_s = 0.2\n")
    with pytest.raises(ConfigError, match="grace_s") as e:
        load_config(MasConfig, p)
    assert "latency_s" in str(e.value)


def test_no_switch_to_disable_it_in_the_file():
    """There is no config key that turns the envelope off (only `mas run --unsafe`)."""
    with pytest.raises(ConfigError, match="enabled"):
        from_mapping(MasConfig, {"envelope": {"enabled": False}})


def test_bad_cutoff_value_names_the_key():
    """An out-of-range cut-off setting names envelope.cutoff.<key>."""
    with pytest.raises(ConfigError, match=r"envelope\.cutoff\.roll_rate_dps"):
        from_mapping(MasConfig, {"envelope": {"cutoff": {"roll_rate_dps": -1.0}}})
