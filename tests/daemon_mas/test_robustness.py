"""The daemon survives bad input and device loss: garbage on the socket is counted and
changes nothing; a motor controller that vanishes latches a motor fault stop."""

from __future__ import annotations

import asyncio
import os
import socket
from pathlib import Path

import pytest

from mas.command_gate import Latch
from mas.core import MasCore
from protocol.messages import FaultFlag
from tests.daemon_mas.conftest import connected_station, running_daemon

pytestmark = pytest.mark.e2e


def latch(core: MasCore) -> Latch | None:
    return core.gate.latch


async def test_garbage_datagrams_are_counted_and_harmless(
    flat_scenario: Path, key_file: Path
) -> None:
    """Random, empty and oversize datagrams are rejected by reason; the session goes on."""
    async with running_daemon(flat_scenario, key_file) as d:
        assert d.listening is not None and d.core is not None
        async with connected_station(d, key_file) as st:
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
                for i in range(300):
                    s.sendto(os.urandom(i % 250) if i % 50 else b"", d.listening)
                    if i % 20 == 0:
                        await asyncio.sleep(0.005)  # let the loop read: no kernel-side drops
                s.sendto(os.urandom(4000), d.listening)
            await asyncio.sleep(0.3)
            rejected = d.core.link.stats().rejected
            assert sum(rejected.values()) >= 290, rejected
            n = len(st.received)
            await st.wait_for(lambda: len(st.received) > n + 3, 3, "telemetry goes on")
            assert st.established and latch(d.core) is Latch.NOT_ENABLED
            # every accepted command is one the station sent: garbage never became one
            assert d.core.gate.accepted <= len(st.sent)


async def test_motor_controller_unplugged_latches_a_motor_fault(
    flat_scenario: Path, key_file: Path
) -> None:
    """The RoboteQ's port vanishes: MOTOR_FAULT in the packets and a latched local fault that
    does not clear by itself."""
    async with running_daemon(flat_scenario, key_file) as d:
        assert d.listening is not None and d.core is not None and d.loopback is not None
        async with connected_station(d, key_file) as st:
            assert d.loopback.motors is not None
            d.loopback.motors.unplug()
            await st.wait_for(
                lambda: st.latest is not None and bool(st.latest.faults & FaultFlag.MOTOR_FAULT),
                5,
                "motor fault flagged",
            )
            core = d.core
            await st.wait_for(lambda: latch(core) is Latch.FAULT, 2, "fault stop")
            assert core.gate.fault_reason.startswith("motor: ")
            await asyncio.sleep(1.5)  # longer than fault_recover_s: still latched
            assert latch(core) is Latch.FAULT
