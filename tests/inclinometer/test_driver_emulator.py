"""The asyncio driver against the byte-exact emulator over a real pty, in both modes.

Waits poll the driver's state with a generous deadline; nothing asserts on timing.
"""

import asyncio
import errno
import math
from collections.abc import Callable
from pathlib import Path
from typing import Literal

import pytest

from mas.inclinometer import gx1, mip
from mas.inclinometer.config import InclinometerConfig
from mas.inclinometer.driver import InclinometerDriver, InclinometerState, describe_open_error
from sim.emulators.inclinometer import InclinometerEmulator

ROLL, PITCH = math.radians(10.0), math.radians(-5.0)


async def until(predicate: Callable[[], bool], timeout: float = 5.0) -> None:
    """Wait until predicate() is true (or fail after a generous timeout)."""
    loop = asyncio.get_running_loop()
    end = loop.time() + timeout
    while not predicate():
        if loop.time() > end:
            raise AssertionError("condition not reached")
        await asyncio.sleep(0.01)


async def rig(
    tmp_path: Path,
    mode: Literal["polled", "continuous"],
    protocol: Literal["gx1", "mip"] = "gx1",
) -> tuple[InclinometerEmulator, InclinometerDriver, "asyncio.Task[None]"]:
    emu = InclinometerEmulator(
        lambda: (ROLL, PITCH, 0.5), protocol=protocol, link=tmp_path / "imu", rate_hz=100
    )
    await emu.start()
    cfg = InclinometerConfig(
        port=str(tmp_path / "imu"),
        mode=mode,
        protocol=protocol,
        poll_period_s=0.01,
        stale_timeout_s=0.5,  # generous: a loaded CI machine must not see a healthy device stale
        reconnect_min_s=0.02,
        reconnect_max_s=0.1,
    )
    drv = InclinometerDriver(cfg)
    task = asyncio.create_task(drv.run())
    return emu, drv, task


async def shutdown(
    emu: InclinometerEmulator, drv: InclinometerDriver, task: "asyncio.Task[None]"
) -> None:
    await drv.stop()
    await asyncio.wait_for(task, 5)
    await emu.stop()


@pytest.mark.parametrize(
    ("mode", "protocol"), [("polled", "gx1"), ("continuous", "gx1"), ("continuous", "mip")]
)
async def test_driver_reads_the_emulated_attitude(tmp_path, mode, protocol):
    """Over a pty the driver reaches OK and publishes the emulator's attitude in {B}."""
    emu, drv, task = await rig(tmp_path, mode, protocol)
    try:
        await until(lambda: drv.state() == InclinometerState.OK and drv.parser_stats.samples > 5)
        r = drv.latest
        assert r is not None
        assert r.roll_rad == pytest.approx(ROLL, abs=math.radians(0.01))
        assert r.pitch_rad == pytest.approx(PITCH, abs=math.radians(0.01))
        if mode == "polled":
            assert emu.stats.polls > 5 and not emu.streaming
        else:
            assert emu.streaming and emu.stats.polls == 0
        assert drv.parser_stats.checksum_errors == 0
    finally:
        await shutdown(emu, drv, task)


async def test_emulator_reply_is_byte_exact():
    """A poll is answered with exactly the encoder's 11 bytes for the device-frame attitude."""
    emu = InclinometerEmulator(lambda: (ROLL, PITCH, 0.0))
    frame = emu.frame()
    assert len(frame) == 11 and frame[0] == 0x0E
    assert frame[:7] == gx1.encode_euler(ROLL, -PITCH, 0.0)[:7]  # pitch_dev = -pitch_B
    assert gx1.checksum(frame) == int.from_bytes(frame[-2:], "big")
    assert InclinometerEmulator(
        lambda: (0.1, 0.2, 0.3), protocol="mip"
    ).frame() == mip.encode_euler(0.1, -0.2, -0.3)


async def test_garbage_and_bad_checksums_are_counted_and_survived(tmp_path):
    """Injected garbage and corrupted frames are counted; good samples keep flowing."""
    emu, drv, task = await rig(tmp_path, "continuous")
    try:
        await until(lambda: drv.state() == InclinometerState.OK)
        emu.inject_garbage(b"\x01\x02\x03\x04")
        emu.corrupt_next(3)
        await until(lambda: drv.parser_stats.checksum_errors >= 3)
        before = drv.parser_stats.samples
        await until(lambda: drv.parser_stats.samples > before + 5)
        assert drv.parser_stats.discarded_bytes >= 4
        await until(lambda: drv.state() == InclinometerState.OK)
    finally:
        await shutdown(emu, drv, task)


@pytest.mark.parametrize("mode", ["polled", "continuous"])
async def test_silence_is_stale_then_recovers(tmp_path, mode):
    """A silent device turns the state STALE; when it speaks again the state returns to OK."""
    emu, drv, task = await rig(tmp_path, mode)
    try:
        await until(lambda: drv.state() == InclinometerState.OK)
        emu.silence(True)
        await until(lambda: drv.state() == InclinometerState.STALE)
        emu.silence(False)
        await until(lambda: drv.state() == InclinometerState.OK)
    finally:
        await shutdown(emu, drv, task)


async def test_unplug_then_replug_reconnects(tmp_path):
    """Unplugging gives UNPLUGGED with a message naming the port; a replug reconnects to OK,
    and continuous mode is requested again from the power-cycled device."""
    emu, drv, task = await rig(tmp_path, "continuous")
    try:
        await until(lambda: drv.state() == InclinometerState.OK)
        emu.unplug()
        await until(lambda: drv.state() == InclinometerState.UNPLUGGED)
        await until(lambda: drv.stats.last_error is not None)
        assert str(tmp_path / "imu") in (drv.stats.last_error or "")
        emu.replug()
        await until(lambda: drv.state() == InclinometerState.OK)
        assert drv.stats.connects >= 2 and emu.streaming
    finally:
        await shutdown(emu, drv, task)


async def test_missing_port_reports_the_fix(tmp_path):
    """A port that does not exist leaves the driver UNPLUGGED with an actionable message."""
    cfg = InclinometerConfig(port=str(tmp_path / "nothing"), reconnect_min_s=0.02)
    drv = InclinometerDriver(cfg)
    task = asyncio.create_task(drv.run())
    try:
        await until(lambda: drv.stats.open_failures >= 2)
        assert drv.state() == InclinometerState.UNPLUGGED
        msg = drv.stats.last_error or ""
        assert "does not exist" in msg and str(tmp_path / "nothing") in msg and "udev" in msg
    finally:
        await drv.stop()
        await asyncio.wait_for(task, 5)


def test_permission_error_names_dialout():
    """EACCES explains the dialout group and the udev rule."""
    msg = describe_open_error("/dev/ttyUSB0", OSError(errno.EACCES, "Permission denied"))
    assert "/dev/ttyUSB0" in msg and "dialout" in msg and "deploy/99-turnover-guard.rules" in msg


def test_config_refuses_polled_mip():
    """MIP devices stream: polled mode with protocol mip is a configuration error."""
    with pytest.raises(ValueError, match="continuous"):
        InclinometerConfig(protocol="mip", mode="polled")


def test_emulator_parses_commands_byte_by_byte():
    """Commands split into single bytes still work: 0x0E answers, 10 00 0e / 10 00 00 switch
    continuous mode, unknown bytes are counted, not fatal."""
    sent: list[bytes] = []

    def capture(data: bytes) -> int:
        sent.append(data)
        return len(data)

    emu = InclinometerEmulator(lambda: (ROLL, PITCH, 0.0))
    emu.port.write = capture  # type: ignore[method-assign]
    for b in gx1.START_CONTINUOUS:
        emu._on_bytes(bytes([b]))
    started = emu.streaming
    for b in gx1.STOP_CONTINUOUS + b"\x0e" + b"\x77":
        emu._on_bytes(bytes([b]))
    assert started and not emu.streaming
    assert emu.stats.polls == 1 and emu.stats.unknown_bytes == 1
    assert len(sent) == 1 and len(sent[0]) == 11
