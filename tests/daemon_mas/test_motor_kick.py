"""The motor task sends the command answering a terrain packet at once (MotorLoop.kick) and
otherwise keeps its period."""

from __future__ import annotations

import asyncio
from collections.abc import Callable

from mas.config import MasConfig
from mas.core import MasCore
from mas.daemon.motors import MotorLoop
from mas.motors.sim import SimMotorDriver

PSK = bytes(range(32))


async def _loop(period_s: float) -> tuple[MotorLoop, SimMotorDriver]:
    cfg = MasConfig()
    geometry = cfg.motors.geometry(cfg.vehicle.track_width_m)
    driver = SimMotorDriver(geometry)
    await driver.open()
    return MotorLoop(MasCore(cfg, PSK), driver, geometry, period_s), driver


async def _until(cond: Callable[[], bool], timeout_s: float = 5.0) -> None:
    async def wait() -> None:
        while not cond():
            await asyncio.sleep(0.001)

    await asyncio.wait_for(wait(), timeout_s)


async def test_a_kick_ticks_at_once_and_the_schedule_follows_it() -> None:
    """With a one-minute period, the first tick runs at start and every kick adds one at once
    (no scheduled tick is waited for)."""
    motors, driver = await _loop(60.0)
    task = asyncio.create_task(motors.run(asyncio.get_running_loop().time()))
    try:
        await _until(lambda: motors.ticks == 1)
        for n in (2, 3, 4):
            motors.kick()
            await _until(lambda: motors.ticks == n)  # noqa: B023 (awaited here)
        assert motors.writes == 4  # one exchange per tick, each a command at the port
    finally:
        motors.stop()
        await asyncio.wait_for(task, 5.0)
        await driver.close()


async def test_without_kicks_it_ticks_every_period() -> None:
    """No kicks: ticks keep coming at the period (here 5 ms), and stop() ends the task."""
    motors, driver = await _loop(0.005)
    task = asyncio.create_task(motors.run(asyncio.get_running_loop().time()))
    try:
        await _until(lambda: motors.ticks >= 5)
    finally:
        motors.stop()
        await asyncio.wait_for(task, 5.0)
        await driver.close()
    assert task.done() and task.exception() is None


async def test_stop_wakes_a_task_waiting_for_its_deadline() -> None:
    """stop() ends a task asleep until a deadline a minute away, without that tick."""
    motors, driver = await _loop(60.0)
    task = asyncio.create_task(motors.run(asyncio.get_running_loop().time()))
    await _until(lambda: motors.ticks == 1)
    motors.stop()
    await asyncio.wait_for(task, 5.0)
    await driver.close()
    assert motors.ticks == 1
