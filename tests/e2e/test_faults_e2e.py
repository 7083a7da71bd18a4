"""The link under faults, end to end: the fault proxy between rcs run and mas run --sim."""

import asyncio
import itertools
import signal

import pytest

from protocol.faultproxy import FaultProxy
from protocol.faults import FaultConfig, directional_models
from tests.e2e.procs import DATA, Procs, truth_speeds

pytestmark = pytest.mark.e2e

BAD = FaultConfig(drop=0.2, delay_s=0.01, jitter_s=0.005, duplicate=0.1, reorder=0.15)


def applied_seq_decreases(cycles: list[dict[str, object]]) -> int:
    """How often the command the MAS applied had a lower sequence than the one before it."""
    seqs = [c["command"]["seq"] for c in cycles if isinstance(c.get("command"), dict)]  # type: ignore[index]
    return sum(1 for a, b in itertools.pairwise(seqs) if b < a)


async def proxied(procs: Procs, key, c2s: FaultConfig, s2c: FaultConfig):
    mas = procs.mas(DATA / "flat-long.toml", key, record=True)
    assert mas.port is not None
    m1, m2 = directional_models(c2s, s2c, seed=7)
    proxy = FaultProxy(("127.0.0.1", mas.port), m1, m2)
    addr = await proxy.start(("127.0.0.1", 0))
    rcs = procs.rcs_run(DATA / "flat-long.toml", addr[1], key)
    return mas, proxy, rcs


async def test_lossy_reordering_link_applies_no_stale_command(procs, key):
    """20 % loss, delay, jitter, duplicates and reordering both ways: the robot still drives,
    duplicates are rejected as replays, and the MAS never applies an older command."""
    mas, proxy, rcs = await proxied(procs, key, BAD, BAD)
    try:
        await asyncio.sleep(5.0)
    finally:
        rcs.stop(signal.SIGTERM)
        proxy.close()
        mas.stop(signal.SIGTERM)
    counts = proxy.counts()
    assert counts["c2s"]["reordered"] > 0 and counts["c2s"]["duplicated"] > 0
    r = mas.report_json()
    assert r["commands_accepted"] > 20
    assert r["packets_rejected"].get("replay", 0) > 0  # the duplicates
    cycles = mas.cycles()
    assert applied_seq_decreases(cycles) == 0
    assert r["distance_m"] > 0.1


async def test_robot_stops_when_the_link_gets_too_bad(procs, key):
    """Driving through a good link, then 90 % loss: the MAS watchdog stops the robot, which
    stays stopped."""
    good = FaultConfig()
    mas, proxy, rcs = await proxied(procs, key, good, good)
    try:
        for _ in range(100):  # until it drives
            await asyncio.sleep(0.1)
            if mas.alive() and rcs.alive() and proxy.counts()["c2s"]["seen"] > 40:
                break
        await asyncio.sleep(1.5)
        proxy.c2s.config = proxy.s2c.config = FaultConfig(drop=0.9)
        await asyncio.sleep(3.0)
    finally:
        rcs.stop(signal.SIGTERM)
        proxy.close()
        mas.stop(signal.SIGTERM)
    r = mas.report_json()
    assert r["watchdog_trips"] >= 1
    speeds = truth_speeds(mas.cycles())
    moving = [t for t, v in speeds if v > 0.3]
    assert moving, "the robot never drove through the good link"
    last = [v for t, v in speeds if t > speeds[-1][0] - 1.0]
    assert max(last) < 0.01  # stopped for the last second
