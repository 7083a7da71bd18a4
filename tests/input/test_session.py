"""The evdev adapter against the fake device: connect, events, force feedback, unplug, reconnect."""

import asyncio
import math
import os
from pathlib import Path

import pytest

from common.cli import UsageError
from rcs.haptics.config import HapticsConfig
from rcs.haptics.ffeffect import FF_SPRING
from rcs.input.config import JoystickConfig
from rcs.input.evdev_device import (
    JoystickSession,
    find_device,
    is_writable,
    open_device,
    read_only_reason,
)
from rcs.input.joystick import Joystick
from rcs.supervisor import Decision, Intent, Measured, Mode, Supervisor
from tests.input.fake_evdev import ABS_X, ABS_Y, BTN_TRIGGER, FakeDevice
from vehicle import VehicleParams
from vehicle.prediction import TerrainPrediction, TerrainSample, TerrainStatus

P = VehicleParams()
FAST = JoystickConfig(device="/dev/input/fake", reconnect_s=0.01)


def session(devices: list[FakeDevice], hcfg: HapticsConfig | None = None) -> JoystickSession:
    """A session whose opener hands out the given fakes in turn (a replug is the next one)."""
    pool = list(devices)

    def opener(path: str) -> FakeDevice:
        if not pool:
            raise UsageError(f"no such input device {path}")
        return pool.pop(0)

    j = Joystick(FAST, P.v_max_mps, P.v_rev_max_mps, P.omega_max_rad_s)
    return JoystickSession(j, FAST, hcfg or HapticsConfig(), opener=opener)


def decision() -> Decision:
    side = TerrainPrediction(
        TerrainStatus.OK, (TerrainSample(0.3, math.radians(14), 0.0),), unknown_distance_m=3.0
    )
    return Supervisor(Mode.FULL, P).step(0.1, Intent(0.3, 0.0), side, Measured(v_mps=0.3))


async def settle() -> None:
    for _ in range(5):
        await asyncio.sleep(0)


async def test_connect_read_and_reflect():
    """Connect picks the spring backend; stick events become the intent; a decision is uploaded."""
    dev = FakeDevice()
    s = session([dev])
    stop = asyncio.Event()
    task = asyncio.create_task(s.run(stop))
    await settle()
    assert s.backend.kind == "spring" and s.connects == 1
    dev.press(BTN_TRIGGER)
    dev.move(ABS_Y, 100)  # pushed forward
    await settle()
    assert s.joystick.intent().v_mps > 0.5
    s.apply(decision())
    assert len(dev.effects) == 1 and dev.effects[0][0] == FF_SPRING
    stop.set()
    await asyncio.wait_for(task, 1.0)
    s.close()
    assert dev.effects == {} and dev.closed


async def test_unplug_stops_and_replug_rearms_and_restores_force():
    """Unplug: lost alarm and zero intent; the replugged device gets the effect again and needs re-arming."""
    first, second = FakeDevice(), FakeDevice()
    s = session([first, second])
    stop = asyncio.Event()
    task = asyncio.create_task(s.run(stop))
    await settle()
    first.press(BTN_TRIGGER)
    first.move(ABS_Y, 100)
    await settle()
    s.apply(decision())
    first.unplug()
    await settle()
    assert not s.joystick.intent().input_ok and "joystick_lost" in s.joystick.alarms
    for _ in range(50):
        await asyncio.sleep(0.005)
        if s.connects == 2:
            break
    assert s.connects == 2 and s.device is second
    assert len(second.effects) == 1  # the last decision re-applied on the new fd
    second.move(ABS_Y, 100)
    await settle()
    assert s.joystick.intent().v_mps == 0.0  # not re-armed
    second.move(ABS_Y, 512)
    second.press(BTN_TRIGGER)
    second.move(ABS_Y, 100)
    await settle()
    assert s.joystick.intent().v_mps > 0.5
    stop.set()
    await asyncio.wait_for(task, 1.0)
    s.close()


async def test_read_only_device_drives_without_force():
    """Opened read-only: input works, force feedback falls back to none."""
    dev = FakeDevice(writable=False)
    s = session([dev])
    s.connect()
    assert not is_writable(dev) and s.backend.kind == "none"
    s.apply(decision())
    assert dev.uploads == []
    s.close()


async def test_unusable_device_is_retried_not_fatal():
    """While no device can be opened the session keeps retrying and the intent is a stop."""
    s = session([])
    stop = asyncio.Event()
    task = asyncio.create_task(s.run(stop))
    await asyncio.sleep(0.03)
    assert s.connects == 0 and not s.joystick.intent().input_ok
    stop.set()
    await asyncio.wait_for(task, 1.0)


async def test_software_spring_follows_the_stick():
    """On a constant-force-only device every stick event recomputes and uploads the force."""
    from rcs.haptics.ffeffect import FF_CONSTANT

    dev = FakeDevice(ff=(FF_CONSTANT,))
    s = session([dev])
    stop = asyncio.Event()
    task = asyncio.create_task(s.run(stop))
    await settle()
    assert s.backend.kind == "constant"
    s.apply(decision())
    n = len(dev.uploads)
    dev.move(ABS_X, 0)  # hard left, past the left-turn cap of the decision
    await settle()
    assert len(dev.uploads) > n
    stop.set()
    await asyncio.wait_for(task, 1.0)
    s.close()


def test_open_device_errors_say_how_to_fix(tmp_path: Path):
    """A missing path or a file that is not an input device gives one actionable line."""
    with pytest.raises(UsageError, match="no such input device"):
        open_device(str(tmp_path / "event99"))
    f = tmp_path / "not-a-device"
    f.write_bytes(b"")
    with pytest.raises(UsageError, match="cannot open"):
        open_device(str(f))


def test_read_only_reason_names_mode_owner_and_group(tmp_path: Path):
    """The read-only warning says what the permissions are and whether we are in the group."""
    f = tmp_path / "event7"
    f.write_bytes(b"")
    f.chmod(0o640)
    why = read_only_reason(str(f))
    assert why.startswith(f"opened read-only: {f} is -rw-r-----") and "in group" in why


def test_find_device_without_dev_input(tmp_path: Path):
    """No input directory at all: a clear error, not a traceback."""
    with pytest.raises(UsageError, match="does not exist"):
        find_device("WingMan", str(tmp_path / "nope"))
    with pytest.raises(UsageError, match="no input device named like"):
        find_device("WingMan", str(tmp_path))


@pytest.mark.hardware
@pytest.mark.skipif(
    not any(Path("/dev/input/by-id").glob("*-event-joystick"))
    if Path("/dev/input/by-id").exists()
    else True,
    reason="needs a joystick under /dev/input/by-id",
)
def test_real_joystick_opens_and_calibrates():  # pragma: no cover - no /dev/input here
    """A real joystick opens, reports whether it is writable, and calibrates its axes."""
    path = str(next(Path("/dev/input/by-id").glob("*-event-joystick")))
    dev = open_device(path)
    try:
        j = Joystick(JoystickConfig(device=path), P.v_max_mps, P.v_rev_max_mps, P.omega_max_rad_s)
        s = JoystickSession(j, JoystickConfig(device=path), HapticsConfig(), opener=lambda p: dev)
        s.connect()
        assert j.connected and os.path.exists(path)
        s.close()
    finally:
        dev.close()
