"""The cycle scheduler: absolute deadlines k * T_s, lateness kept, missed cycles skipped."""

import asyncio
import time

import pytest

from mas.daemon.samples import SampleStats
from mas.daemon.scheduler import CycleScheduler


async def test_deadlines_do_not_drift() -> None:
    """Over many cycles every deadline is exactly start + k * T_s and no cycle starts early."""
    loop = asyncio.get_running_loop()
    period = 0.005
    sched = CycleScheduler(period, loop.time() + 0.01, spin_s=0.002)
    ticks = [await sched.next() for _ in range(200)]
    for t in ticks:
        assert t.deadline_s == pytest.approx(sched.start_s + t.k * period, abs=1e-12)
        assert t.woke_s >= t.deadline_s
    ks = [t.k for t in ticks]
    assert ks == sorted(set(ks))  # strictly increasing, never repeated
    assert ks[-1] + 1 == len(ks) + sched.skipped  # every index ran or was counted as skipped
    assert sched.lateness_ms.count == len(ticks)
    # Generous: the machine is shared. A drifting scheduler would be late by the sum of its
    # wake-up errors (hundreds of ms here); an absolute one only by the last wake-up's.
    assert ticks[-1].woke_s - ticks[-1].deadline_s < 0.1


async def test_a_blocked_loop_skips_cycles_instead_of_bursting() -> None:
    """After the loop was blocked for several periods the next cycle is the newest deadline,
    and the skipped ones are counted."""
    loop = asyncio.get_running_loop()
    period = 0.01
    sched = CycleScheduler(period, loop.time(), spin_s=0.002)
    await sched.next()
    time.sleep(0.08)  # hold the loop for 8 periods
    t = await sched.next()
    assert sched.skipped >= 5
    assert loop.time() - t.deadline_s < 2 * period + 0.05  # not a stale deadline from the past
    nxt = await sched.next()
    assert nxt.k == t.k + 1


def test_sample_stats_percentiles_and_bounded_memory() -> None:
    """Percentiles are nearest-rank, max is exact, and memory stays at the capacity."""
    s = SampleStats(capacity=100)
    for v in range(1, 1001):
        s.add(float(v))
    s.add(float("nan"))
    assert s.count == 1000 and s.max == 1000.0 and len(s.values()) == 100
    small = SampleStats()
    for x in (5.0, 1.0, 3.0, 2.0, 4.0):
        small.add(x)
    assert small.percentile(50) == 3.0 and small.percentile(99) == 5.0
    assert small.summary("x_ms") == {"x_ms_p50": 3.0, "x_ms_p99": 5.0, "x_ms_max": 5.0}
    assert SampleStats().percentile(50) is None
