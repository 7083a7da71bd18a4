"""MasCore's response time: a terrain packet sent -> the first command answering it received."""

from dataclasses import replace
from pathlib import Path

import pytest

from protocol.faults import FaultConfig
from sim.runner import RunOptions, run_scenario
from sim.scenario import Scenario, load_scenario

SCENARIOS = Path(__file__).resolve().parents[2] / "sim" / "scenarios"


@pytest.fixture(scope="module")
def short_path1() -> Scenario:
    return replace(load_scenario(SCENARIOS / "path1.toml"), duration_s=1.5)


def test_each_packet_answered_once_after_both_link_delays(short_path1: Scenario) -> None:
    """With 4 ms each way, every answered packet takes 8 ms, counted once per packet."""
    opts = RunOptions(supervisor="full", render=False, link=FaultConfig(delay_s=0.004))
    res = run_scenario(short_path1, opts)
    times = res.mas.stats.response_ms
    # the RCS answers every new packet at once: all but the ones before the link was up, and
    # the last one still in flight
    assert res.mas.stats.cycles - 3 <= len(times) <= res.mas.stats.cycles
    assert times == pytest.approx([8.0] * len(times), abs=1e-6)


def test_a_stream_command_for_an_already_answered_packet_is_not_counted(
    short_path1: Scenario,
) -> None:
    """The RCS streams commands every T_s/2 carrying the same terrain cycle: only the first counts."""
    res = run_scenario(short_path1, RunOptions(supervisor="none", render=False))
    assert res.mas.gate.accepted > len(res.mas.stats.response_ms) > 0
    assert len(res.mas.stats.response_ms) <= res.mas.stats.cycles
