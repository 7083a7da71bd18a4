"""The scenario's [[fault]]s in loopback mode: the telemetry flags them and the robot stops
(the MAS's own stop: a sensor lost for longer than sensor_loss_stop_s, or the command
watchdog when the link drops). In-process, so the world's truth can be checked."""

from __future__ import annotations

import asyncio
from pathlib import Path

import pytest

from mas.command_gate import Latch
from mas.daemon.daemon import MasDaemon
from mas.daemon.probe import ScriptedStation
from protocol.keys import load_key
from protocol.messages import FaultFlag
from tests.daemon_mas.conftest import running_daemon, write_scenario

pytestmark = pytest.mark.e2e

FAULT = """
[[fault]]
t_s = {t}
kind = "{kind}"
duration_s = {d}
"""


async def drive(d: MasDaemon, key: Path) -> ScriptedStation:
    assert d.listening is not None
    st = ScriptedStation(load_key(key), d.listening)
    await st.start()
    await st.wait_for(lambda: st.established, 5, "handshake")
    st.set(0.0, reenable=True)
    await st.wait_for(
        lambda: st.latest is not None and not st.latest.faults & FaultFlag.NOT_ENABLED, 3, "enabled"
    )
    st.set(0.5)
    return st


def moving(d: MasDaemon) -> bool:
    return d.loopback is not None and d.loopback.world.state.v_mps > 0.3


@pytest.mark.parametrize(
    ("kind", "flag"),
    [("camera_stall", FaultFlag.CAMERA_STALE), ("imu_unplug", FaultFlag.IMU_FAULT)],
)
async def test_lost_sensor_is_flagged_and_stops_the_robot(
    tmp_path: Path, key_file: Path, kind: str, flag: FaultFlag
) -> None:
    """During the fault the packets carry the sensor's flag; once it has lasted
    sensor_loss_stop_s the MAS latches a local fault stop (whatever the operator commands);
    after the sensor is back it waits for a re-enable."""
    scenario = write_scenario(tmp_path, kind, FAULT.format(t=2.0, kind=kind, d=1.6))
    async with running_daemon(scenario, key_file, sensor_loss_stop_s=0.5, fault_recover_s=0.3) as d:
        st = await drive(d, key_file)
        try:
            await st.wait_for(lambda: moving(d), 5, "moving")
            await st.wait_for(
                lambda: st.latest is not None and bool(st.latest.faults & flag), 5, "flagged"
            )
            await st.wait_for(
                lambda: d.core is not None and d.core.gate.latch is Latch.FAULT, 3, "fault stop"
            )
            assert d.core is not None and d.core.gate.fault_reason.startswith(
                "camera" if kind == "camera_stall" else "inclinometer"
            )
            await st.wait_for(
                lambda: (
                    st.latest is not None
                    and bool(st.latest.faults & FaultFlag.WATCHDOG_STOP_LATCHED)
                ),
                1,
                "latched stop in the packets",
            )
            lb = d.loopback
            assert lb is not None
            await st.wait_for(lambda: abs(lb.world.state.v_mps) < 1e-3, 3, "standstill")
            await st.wait_for(
                lambda: d.core is not None and d.core.gate.latch is Latch.NOT_ENABLED,
                6,
                "sensor back, waiting for a re-enable",
            )
            assert st.latest is not None and not st.latest.faults & flag
            await asyncio.sleep(0.3)
            assert abs(lb.world.state.v_mps) < 1e-3  # the pushed stick does not restart it
        finally:
            await st.close()


async def test_link_drop_trips_the_command_watchdog(tmp_path: Path, key_file: Path) -> None:
    """link_drop: the MAS's socket drops everything both ways; its command watchdog stops the
    robot and latches; packets resume after the drop, flagged as a latched stop."""
    scenario = write_scenario(tmp_path, "drop", FAULT.format(t=2.0, kind="link_drop", d=0.7))
    async with running_daemon(scenario, key_file) as d:
        st = await drive(d, key_file)
        try:
            await st.wait_for(lambda: moving(d), 5, "moving")
            await st.wait_for(
                lambda: d.core is not None and d.core.gate.watchdog_trips == 1, 4, "watchdog trip"
            )
            lb = d.loopback
            assert lb is not None
            await st.wait_for(lambda: abs(lb.world.state.v_mps) < 1e-3, 3, "standstill")
            assert d.udp is not None and d.udp.dropped_in > 0 and d.udp.dropped_out > 0
            n = len(st.received)
            await st.wait_for(lambda: len(st.received) > n + 3, 4, "packets again")
            assert st.latest is not None and st.latest.faults & FaultFlag.WATCHDOG_STOP_LATCHED
            assert lb.stops and 0.0 < lb.stops[0].distance_m < 1.0
        finally:
            await st.close()
