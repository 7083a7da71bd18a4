"""The RoboteQ driver against the byte-exact emulator on a real pty (pyserial-asyncio-fast)."""

import asyncio
import errno
import time
from collections.abc import AsyncIterator, Callable
from pathlib import Path

import pytest

from mas.motors import create_driver
from mas.motors.base import MotorError, MotorState
from mas.motors.codec import FaultFlags
from mas.motors.config import MotorsConfig
from mas.motors.roboteq import RoboteqDriver, describe_open_error
from sim.emulators.motor_controller import PtyMotorController
from sim.emulators.roboteq_model import RoboteqModel

# Generous: the machine is shared, and tests never assert on timing.
TIMEOUT_S = 0.5


def make_driver(port: str, **kw: object) -> RoboteqDriver:
    opts: dict[str, object] = {
        "reply_timeout_s": TIMEOUT_S,
        "controller_watchdog_ms": 350,
        "accel_tenths": 30000,
        "decel_tenths": 20000,
    }
    opts.update(kw)
    return RoboteqDriver(port, **opts)  # type: ignore[arg-type]


@pytest.fixture
async def emu() -> AsyncIterator[PtyMotorController]:
    async with PtyMotorController(RoboteqModel(firmware="Roboteq v2.1 TEST")) as e:
        yield e


async def wait_until(cond: Callable[[], bool], timeout_s: float = 3.0) -> bool:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if cond():
            return True
        await asyncio.sleep(0.01)
    return bool(cond())


async def test_open_configures_controller(emu: PtyMotorController) -> None:
    """Open turns echo off, reads the firmware, sets ^RWD/^MAC/^MDEC and commands zero."""
    drv = make_driver(emu.port)
    await drv.open()
    try:
        m = emu.model
        assert drv.status.state is MotorState.READY
        assert drv.status.firmware == "Roboteq v2.1 TEST"
        assert m.echo is False and m.watchdog_ms == 350
        assert [(c.mac, c.mdec) for c in m.motors] == [(30000, 20000), (30000, 20000)]
        assert m.commanded_rpm == (0.0, 0.0)
        sent = bytes(emu.received_log)
        assert sent.startswith(b"^ECHOF 1\r?FID\r^RWD 350\r^MAC 1 30000\r^MDEC 1 20000\r")
        assert b"!S 1 0\r!S 2 0\r" in sent and b"!MG" not in sent  # never releases an e-stop
    finally:
        await drv.close()


@pytest.mark.parametrize("disable_echo", [True, False])
async def test_speeds_round_trip_with_and_without_echo(
    emu: PtyMotorController, disable_echo: bool
) -> None:
    """set_speeds reaches the motors and read_speeds reads them back, echo on or off."""
    drv = make_driver(emu.port, disable_echo=disable_echo, left_channel=2, right_channel=1)
    await drv.open()
    try:
        assert drv.status.echo_active is (not disable_echo)
        assert await drv.set_speeds(120.4, -300.0)
        assert emu.model.commanded_rpm == (-300.0, 120.0)  # left track is on channel 2
        assert await wait_until(lambda: emu.model.actual_rpm == (-300.0, 120.0))
        assert await drv.read_speeds() == (120.0, -300.0)
        assert drv.status.errors == 0
    finally:
        await drv.close()
    assert emu.model.commanded_rpm == (0.0, 0.0)  # close commands zero


async def test_command_and_read_in_one_write(emu: PtyMotorController) -> None:
    """command_and_read sends both speeds and the ?S query in one write and returns both."""
    drv = make_driver(emu.port, accel_tenths=500000)
    await drv.open()
    try:
        ok, measured = await drv.command_and_read(300.0, -300.0)
        assert ok and measured is not None
        assert b"!S 1 300\r!S 2 -300\r?S\r" in bytes(emu.received_log)
        for _ in range(100):
            ok, measured = await drv.command_and_read(300.0, -300.0)
            if measured == (300.0, -300.0):
                break
            await asyncio.sleep(0.01)
        assert ok and measured == (300.0, -300.0)
    finally:
        await drv.close()


async def test_open_loop_mode_sends_power_levels(emu: PtyMotorController) -> None:
    """In open_loop mode RPM is sent as !G relative to max_rpm."""
    drv = make_driver(emu.port, command_mode="open_loop", max_rpm=3000.0)
    await drv.open()
    try:
        assert await drv.set_speeds(1500.0, -3000.0)
        assert b"!G 1 500\r!G 2 -1000\r" in bytes(emu.received_log)
    finally:
        await drv.close()


async def test_command_listener_gets_write_times(emu: PtyMotorController) -> None:
    """Every command written is reported with its monotonic write time and the clamped RPM."""
    drv = make_driver(emu.port, max_rpm=1000.0)
    seen: list[tuple[float, float, float]] = []
    drv.add_command_listener(lambda t, left, right: seen.append((t, left, right)))
    await drv.open()
    try:
        before = time.monotonic()
        await drv.set_speeds(250.0, 5000.0)
        await drv.stop()
        after = time.monotonic()
        assert [(left, right) for _, left, right in seen] == [
            (0.0, 0.0),
            (250.0, 1000.0),
            (0.0, 0.0),
        ]
        assert all(before <= t <= after for t, _, _ in seen[1:])
        assert drv.status.last_command == seen[-1]
    finally:
        await drv.close()


async def test_nonfinite_speed_commands_zero(emu: PtyMotorController) -> None:
    """A NaN request is sent as zero, never as garbage bytes."""
    drv = make_driver(emu.port)
    await drv.open()
    try:
        await drv.set_speeds(100.0, 100.0)
        assert await drv.set_speeds(float("nan"), 100.0)
        assert emu.model.commanded_rpm == (0.0, 100.0)
    finally:
        await drv.close()


async def test_controller_watchdog_stops_motors_when_host_goes_quiet(
    emu: PtyMotorController,
) -> None:
    """When commands stop, the emulated controller's ^RWD trips and the motors ramp to zero."""
    drv = make_driver(emu.port, controller_watchdog_ms=300, accel_tenths=500000)
    await drv.open()
    try:
        for _ in range(300):  # keep commanding until the motors are up to speed
            await drv.set_speeds(800.0, 800.0)
            if emu.model.actual_rpm == (800.0, 800.0):
                break
            await asyncio.sleep(0.01)
        assert emu.model.actual_rpm == (800.0, 800.0)

        async def query_only() -> bool:  # queries must not feed the controller's watchdog
            await drv.read_speeds()
            return emu.model.watchdog_tripped

        end = time.monotonic() + 3.0
        while not await query_only() and time.monotonic() < end:
            await asyncio.sleep(0.02)
        assert emu.model.watchdog_tripped
        assert emu.model.commanded_rpm == (0.0, 0.0)
        assert await wait_until(lambda: emu.model.actual_rpm == (0.0, 0.0))
        assert drv.status.state is MotorState.READY  # a controller-side stop is not a link fault
        assert await drv.set_speeds(100.0, 100.0)
        assert not emu.model.watchdog_tripped
    finally:
        await drv.close()


async def test_unplug_latches_fault_without_raising(emu: PtyMotorController) -> None:
    """Closing the pty master (unplug) faults the driver; calls return False/None, never raise."""
    drv = make_driver(emu.port)
    await drv.open()
    await drv.set_speeds(100.0, 100.0)
    emu.unplug()
    assert await wait_until(lambda: drv.status.state is MotorState.FAULT)
    assert "closed" in (drv.status.fault or "")
    assert await drv.set_speeds(100.0, 100.0) is False
    assert await drv.stop() is False
    assert await drv.read_speeds() is None
    assert await drv.read_faults() is None
    with pytest.raises(MotorError, match="does not exist"):
        await drv.reconnect()
    await drv.close()


async def test_replug_and_reconnect_via_symlink(tmp_path: Path) -> None:
    """After an unplug the driver stays faulted until reconnect(); then it works on the new pty."""
    link = tmp_path / "roboteq"
    async with PtyMotorController(symlink=link) as emu:
        drv = make_driver(str(link))
        await drv.open()
        emu.unplug()
        assert await wait_until(lambda: drv.status.state is MotorState.FAULT)
        emu.replug()
        assert await drv.set_speeds(50.0, 50.0) is False  # no automatic restart
        await drv.reconnect()
        assert drv.status.state is MotorState.READY
        assert await drv.set_speeds(50.0, 50.0)
        assert emu.model.commanded_rpm == (50.0, 50.0)
        await drv.close()


async def test_silence_latches_fault_after_consecutive_timeouts(emu: PtyMotorController) -> None:
    """A controller that stops answering faults the driver after max_consecutive_errors tries."""
    drv = make_driver(emu.port, reply_timeout_s=0.1, max_consecutive_errors=2)
    await drv.open()
    try:
        emu.silence()
        assert await drv.set_speeds(10.0, 10.0) is False
        first = (drv.status.state, drv.status.consecutive_errors)
        assert await drv.set_speeds(10.0, 10.0) is False
        assert first == (MotorState.READY, 1)
        assert drv.status.state is MotorState.FAULT
        assert "no reply" in (drv.status.fault or "")
        emu.silence(False)
        assert await drv.set_speeds(10.0, 10.0) is False  # latched: no automatic recovery
        assert await drv.stop()  # but stopping is still attempted, and works
        await drv.reconnect()
        assert await drv.set_speeds(10.0, 10.0)
    finally:
        await drv.close()


async def test_garbage_resync(emu: PtyMotorController) -> None:
    """Line noise before and between replies is skipped; exchanges keep succeeding."""
    drv = make_driver(emu.port, disable_echo=False)
    await drv.open()
    try:
        for i in range(5):
            emu.inject(b"\x00\xff\x13noise" + bytes([0x80 + i]) + b"junk line\r")
            assert await drv.set_speeds(10.0 * i, -10.0 * i)
            assert emu.model.commanded_rpm == (10.0 * i, -10.0 * i)
        assert await drv.read_speeds() is not None
        assert drv.status.garbage_bytes > 0 and drv.status.errors == 0
    finally:
        await drv.close()


async def test_split_reads() -> None:
    """Replies delivered two bytes at a time are reassembled."""
    async with PtyMotorController(reply_chunk_bytes=2) as emu:
        drv = make_driver(emu.port, disable_echo=False)
        await drv.open()
        try:
            assert await drv.set_speeds(7.0, 8.0)
            assert await drv.read_speeds() is not None
            assert drv.status.firmware
        finally:
            await drv.close()


async def test_refused_command_counts_as_error(emu: PtyMotorController) -> None:
    """A '-' reply makes the call return False and counts an error without latching at once."""
    drv = make_driver(emu.port, left_channel=1, right_channel=2)
    await drv.open()
    try:
        emu.model.channels = 1  # the controller now rejects channel 2
        assert await drv.set_speeds(10.0, 10.0) is False
        assert drv.status.errors == 1 and drv.status.state is MotorState.READY
    finally:
        emu.model.channels = 2
        await drv.close()


async def test_emergency_stop_and_faults(emu: PtyMotorController) -> None:
    """emergency_stop sets the controller's e-stop (FF bit 16) until an explicit release."""
    drv = make_driver(emu.port)
    await drv.open()
    try:
        await drv.set_speeds(500.0, 500.0)
        assert await drv.emergency_stop()
        assert await drv.read_faults() == FaultFlags.EMERGENCY_STOP
        assert emu.model.actual_rpm == (0.0, 0.0)
        assert await drv.release_emergency_stop()
        assert await drv.read_faults() == FaultFlags.NONE
    finally:
        await drv.close()


async def test_open_keeps_latched_estop(emu: PtyMotorController) -> None:
    """A controller already in e-stop stays there after open, and the flag is visible."""
    emu.model.receive(b"!EX\r", time.monotonic())
    drv = make_driver(emu.port)
    await drv.open()
    try:
        assert emu.model.estop
        assert FaultFlags.EMERGENCY_STOP in drv.status.fault_flags
    finally:
        await drv.close()


async def test_missing_port_error_names_port_and_fix(tmp_path: Path) -> None:
    """Opening a port that does not exist raises MotorError naming the port and the udev fix."""
    port = str(tmp_path / "ttyACM9")
    drv = make_driver(port)
    with pytest.raises(MotorError) as info:
        await drv.open()
    assert port in str(info.value) and "99-turnover-guard.rules" in str(info.value)
    assert drv.status.state is MotorState.FAULT


async def test_not_a_controller(tmp_path: Path) -> None:
    """A port where nothing answers fails open with a one-line error, and is released."""
    async with PtyMotorController() as emu:
        emu.silence()
        drv = make_driver(emu.port, reply_timeout_s=0.05)
        with pytest.raises(MotorError, match="did not accept"):
            await drv.open()
        assert drv.status.state is MotorState.FAULT


def test_permission_and_busy_messages() -> None:
    """EACCES names the dialout group and the udev rule; EBUSY names the other program."""
    denied = describe_open_error("/dev/roboteq", OSError(errno.EACCES, "Permission denied"))
    assert "/dev/roboteq" in denied and "dialout" in denied and "udev" in denied
    busy = describe_open_error("/dev/roboteq", OSError(errno.EBUSY, "busy"))
    assert "busy" in busy and "ModemManager" in busy


def test_registry_builds_backends() -> None:
    """create_driver picks the backend by name and refuses a ^RWD shorter than MAS + 100 ms."""
    cfg = MotorsConfig(port="/dev/null", controller_watchdog_ms=350)
    drv = create_driver(cfg, track_width_m=0.48, host_watchdog_s=0.25)
    assert isinstance(drv, RoboteqDriver)
    with pytest.raises(ValueError, match="at least 400"):
        create_driver(cfg, track_width_m=0.48, host_watchdog_s=0.3)
