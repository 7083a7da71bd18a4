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


def _answered_after(left_s: float | None) -> list[float]:
    """Publish one packet at t = 1.0, say it left at ``left_s``, answer it at t = 1.003."""
    import random

    from mas.config import MasConfig
    from mas.core import MasCore, SensorInputs
    from rcs.config import RcsConfig
    from rcs.core import RcsCore

    rng = random.Random(3)
    psk = bytes(range(32))
    mas_addr, rcs_addr = ("10.0.0.1", 47800), ("10.0.0.2", 40000)
    mas = MasCore(MasConfig(), psk, random_bytes=rng.randbytes)
    rcs = RcsCore(RcsConfig(), psk, mas_addr, random_bytes=rng.randbytes)

    def exchange(now: float) -> None:
        for _ in range(6):
            for data, _a in rcs.link.datagrams_to_send(now):
                mas.receive_datagram(data, rcs_addr, now)
            for data, _a in mas.link.datagrams_to_send(now):
                rcs.receive_datagram(data, mas_addr, now)

    rcs.connect(0.0)
    exchange(0.0)
    mas.sense(1.0, SensorInputs(frame_t_s=1.0))
    assert mas.publish(1.0) is not None
    if left_s is not None:
        mas.packet_left(left_s)
    sent = mas.link.datagrams_to_send(1.0)
    for data, _a in sent:
        rcs.receive_datagram(data, mas_addr, 1.002)  # the RCS answers at once
    for data, _a in rcs.link.datagrams_to_send(1.002):
        mas.receive_datagram(data, rcs_addr, 1.003)
    return mas.stats.response_ms


def test_response_time_counts_from_when_the_packet_left() -> None:
    """packet_left(t) moves the start of the packet's response time from its stamp to t."""
    assert _answered_after(None) == pytest.approx([3.0])
    assert _answered_after(1.0005) == pytest.approx([2.5])
