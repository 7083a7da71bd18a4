"""Event-loop stalls: the monitor thread sees them while they last; the daemon then latches a
LOOP_STALL local fault and the robot stops."""

import asyncio
import time
from pathlib import Path

from mas.command_gate import Latch
from mas.core import MasCore
from mas.daemon.stall import LoopStallMonitor
from protocol.messages import FaultFlag
from tests.daemon_mas.conftest import running_daemon


def latch(core: MasCore) -> Latch | None:
    """The gate's latch (a call, so the type checker does not pin it after an assert)."""
    return core.gate.latch


async def test_monitor_thread_sees_a_stall_while_the_loop_is_blocked() -> None:
    """The thread flags a blocked loop before the loop runs again; beat() then reports it."""
    mon = LoopStallMonitor(0.1, poll_s=0.01)
    mon.start()
    try:
        assert mon.beat() is None
        time.sleep(0.3)  # the loop is blocked here
        stall = mon.beat()
        assert stall is not None and stall.seen_by_thread
        assert stall.duration_s >= 0.3
        assert mon.beat() is None
    finally:
        mon.stop()


async def test_blocked_loop_latches_loop_stall(flat_scenario: Path, key_file: Path) -> None:
    """time.sleep in a loop callback: the daemon latches a LOOP_STALL fault stop on resuming,
    and after the recovery time it waits for an operator re-enable."""
    async with running_daemon(flat_scenario, key_file, loop_stall_s=0.2, fault_recover_s=0.5) as d:
        assert d.core is not None
        await asyncio.sleep(0.3)
        assert latch(d.core) is Latch.NOT_ENABLED
        loop = asyncio.get_running_loop()
        loop.call_soon(time.sleep, 0.45)
        await asyncio.sleep(0.2)
        assert latch(d.core) is Latch.FAULT
        assert d.core.gate.fault_reason.startswith("loop stall")
        assert d.monitor.stalls >= 1
        assert d.core.extra_faults & FaultFlag.LOOP_STALL
        tm = d.core.last_telemetry
        assert tm is not None and tm.faults & FaultFlag.LOOP_STALL
        deadline = loop.time() + 5
        while latch(d.core) is Latch.FAULT and loop.time() < deadline:
            await asyncio.sleep(0.05)
        assert latch(d.core) is Latch.NOT_ENABLED
