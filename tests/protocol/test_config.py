"""Link configuration: validation, the daemon [link] sections, and the stats report shape."""

from __future__ import annotations

from pathlib import Path

import pytest

from common.config import ConfigError, from_mapping, to_mapping
from mas.config import MasLinkConfig, load_mas_config
from protocol.link import LinkConfig
from protocol.stats import LinkStats
from rcs.config import RcsLinkConfig, load_rcs_config
from tests.protocol.helpers import connect, make_net

DEPLOY = Path(__file__).resolve().parents[2] / "deploy"


@pytest.mark.parametrize(
    "kwargs",
    [
        {"cycle_period_s": 0.0},
        {"cycle_period_s": float("inf")},
        {"lost_after_cycles": 1},
        {"heartbeat_interval_s": 2.0},  # not shorter than lost_after_s = 1.0
        {"handshake_retry_s": 1.0, "handshake_retry_max_s": 0.5},
    ],
)
def test_bad_link_config_refused(kwargs: dict[str, float]) -> None:
    """Inconsistent timings raise ValueError naming the key."""
    with pytest.raises(ValueError, match=next(iter(kwargs)).split("_max")[0]):
        LinkConfig(**kwargs)  # type: ignore[arg-type]


def test_link_config_from_toml_mapping() -> None:
    """LinkConfig validates as a config section: limits and unknown keys give ConfigError."""
    assert from_mapping(LinkConfig, {"lost_after_cycles": 5}).lost_after_s == pytest.approx(0.5)
    with pytest.raises(ConfigError, match="lost_after_cycles"):
        from_mapping(LinkConfig, {"lost_after_cycles": 0})
    with pytest.raises(ConfigError, match="replay_windw"):
        from_mapping(LinkConfig, {"replay_windw": 64})


def test_daemon_sections_build_link_configs() -> None:
    """Both example configs carry lost_after_cycles; for_cycle() gives heartbeats every T_s."""
    for link in (
        load_mas_config(DEPLOY / "mas.example.toml").link,
        load_rcs_config(DEPLOY / "rcs.example.toml").link,
    ):
        cfg = LinkConfig.for_cycle(link.cycle_period_s, link.lost_after_cycles)
        assert cfg.lost_after_s == pytest.approx(1.0)
        assert cfg.heartbeat_interval_s == link.cycle_period_s


def test_daemon_link_sections_keep_their_keys_and_defaults() -> None:
    """[link] has listen on the MAS and peer on the RCS, and the same key file and timing keys,
    defaults and limits on both."""
    common = {
        "key_file": "/etc/turnover-guard/link.key",
        "cycle_period_s": 0.1,
        "lost_after_cycles": 10,
        "busy_poll_s": 0.003,
    }
    assert to_mapping(MasLinkConfig()) == {**common, "listen": "0.0.0.0:47800"}
    assert to_mapping(RcsLinkConfig()) == {**common, "peer": "127.0.0.1:47800"}
    for section in (MasLinkConfig, RcsLinkConfig):
        with pytest.raises(ConfigError, match="cycle_period_s"):
            from_mapping(section, {"cycle_period_s": 0.005})
        with pytest.raises(ConfigError, match="lost_after_cycles"):
            from_mapping(section, {"lost_after_cycles": 1})
        for bad in (-0.001, 0.06):
            with pytest.raises(ConfigError, match="busy_poll_s"):
                from_mapping(section, {"busy_poll_s": bad})
    with pytest.raises(ConfigError, match="peer"):
        from_mapping(MasLinkConfig, {"peer": "1.2.3.4:5"})  # each daemon has only its own address
    with pytest.raises(ConfigError, match="listen"):
        from_mapping(RcsLinkConfig, {"listen": "0.0.0.0:1"})
    cfg = from_mapping(
        RcsLinkConfig, {"cycle_period_s": 0.05, "lost_after_cycles": 4}
    ).link_config()
    assert cfg.lost_after_s == pytest.approx(0.2) and cfg.heartbeat_interval_s == 0.05


def test_poll_window_is_busy_poll_s_capped_at_a_quarter_cycle() -> None:
    """The poll window is busy_poll_s, never more than T_s/4, and 0 turns polling off."""
    for section in (MasLinkConfig, RcsLinkConfig):
        assert section().poll_window_s == pytest.approx(0.003)
        short = from_mapping(section, {"cycle_period_s": 0.008})
        assert short.poll_window_s == pytest.approx(0.002)
        assert from_mapping(section, {"busy_poll_s": 0}).poll_window_s == 0.0


def test_stats_report_shape() -> None:
    """report() has the demo report's link keys, in ms, plus the per-reason breakdown."""
    net = make_net()
    connect(net)
    net.run_until(2.0)
    net.server.receive_datagram(b"junk", ("1.1.1.1", 1), net.now)
    rep = net.server.stats().report()
    assert set(rep) == {
        "rtt_ms_p50",
        "rtt_ms_p99",
        "sent",
        "received",
        "rejected",
        "packets_rejected",
    }
    assert rep["rejected"] == 1 and rep["packets_rejected"] == {"too_short": 1}
    assert rep["rtt_ms_p50"] is not None and rep["rtt_ms_p50"] >= 0
    empty = LinkStats(
        role="client", state="connecting", session_id=None, sent=0, received=0, accepted=0
    )
    assert empty.report()["rtt_ms_p50"] is None and empty.to_dict()["rejected_total"] == 0
