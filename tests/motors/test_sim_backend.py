"""The in-process ``sim`` motor backend and the [motors] config section."""

from pathlib import Path

import pytest

from common.config import ConfigError, from_mapping
from mas.config import MasConfig, load_mas_config
from mas.motors import create_driver
from mas.motors.base import MotorError, MotorState
from mas.motors.codec import FaultFlags
from mas.motors.config import MotorsConfig
from mas.motors.sim import SimMotorDriver

DEPLOY = Path(__file__).resolve().parents[2] / "deploy"


def make(**kw: object) -> tuple[SimMotorDriver, list[tuple[float, float, float]]]:
    got: list[tuple[float, float, float]] = []
    cfg = MotorsConfig(backend="sim", right_direction=-1)
    drv = create_driver(
        cfg, track_width_m=0.48, sink=lambda t, left, right: got.append((t, left, right)), **kw
    )
    assert isinstance(drv, SimMotorDriver)
    return drv, got


async def test_sink_receives_track_speeds() -> None:
    """Commands reach the sink as track speeds in m/s, undoing the motor direction."""
    clock = iter([1.0, 2.0, 3.0])
    drv, got = make(clock=lambda: next(clock))
    await drv.open()
    cmd = drv.geometry.motor_command(0.5, 0.0)
    assert await drv.set_speeds(cmd.left_rpm, cmd.right_rpm)
    assert got[0] == (1.0, 0.0, 0.0)  # open commands zero
    assert got[1][0] == 2.0 and got[1][1:] == pytest.approx((0.5, 0.5))
    assert await drv.read_speeds() == pytest.approx((cmd.left_rpm, cmd.right_rpm))
    ok, measured = await drv.command_and_read(0.0, 0.0)  # the interface's default pairing
    assert ok and measured == (0.0, 0.0) and got[-1][1:] == (0.0, 0.0)


async def test_readback_from_simulator() -> None:
    """read_speeds converts the simulator's track speeds back to signed motor RPM."""
    drv, _ = make(readback=lambda: (0.2, 0.2))
    await drv.open()
    left, right = await drv.read_speeds() or (0.0, 0.0)
    assert left == pytest.approx(0.2 * drv.geometry.rpm_per_mps) and right == pytest.approx(-left)


async def test_fault_and_estop() -> None:
    """An injected fault refuses commands but still stops; e-stop holds zero until release."""
    drv, got = make()
    await drv.open()
    assert await drv.emergency_stop()
    await drv.set_speeds(500.0, 500.0)
    assert got[-1][1:] == (0.0, 0.0)
    assert await drv.read_faults() == FaultFlags.EMERGENCY_STOP
    assert await drv.release_emergency_stop()
    drv.inject_fault("cable cut")
    assert drv.status.state is MotorState.FAULT
    assert await drv.set_speeds(100.0, 100.0) is False
    await drv.stop()
    assert got[-1][1:] == (0.0, 0.0)
    with pytest.raises(MotorError, match="cable cut"):
        await drv.open()


def test_example_config_motors_section() -> None:
    """deploy/mas.example.toml carries a [motors] section that validates."""
    cfg = load_mas_config(DEPLOY / "mas.example.toml").motors
    assert cfg.backend == "roboteq" and cfg.port == "/dev/roboteq"
    assert cfg.controller_watchdog_ms >= 250 + 100


@pytest.mark.parametrize(
    ("motors", "key"),
    [
        ({"left_direction": 0}, "motors.left_direction"),
        ({"left_channel": 2, "right_channel": 2}, "motors.right_channel"),
        ({"backend": "canbus"}, "motors.backend"),
        ({"gear_ratio": -1.0}, "motors.gear_ratio"),
        ({"watchdog_ms": 300}, "motors.watchdog_ms"),
    ],
)
def test_bad_motor_config_names_key(motors: dict[str, object], key: str) -> None:
    """A bad [motors] value is a ConfigError naming the dotted key."""
    with pytest.raises(ConfigError) as info:
        from_mapping(MasConfig, {"motors": motors}, source="mas.toml")
    assert info.value.key == key and "mas.toml" in str(info.value)


def test_watchdog_headroom() -> None:
    """^RWD must outlast the MAS command watchdog by at least 100 ms."""
    MotorsConfig(controller_watchdog_ms=350).check_watchdog(0.25)
    with pytest.raises(ValueError, match="at least 350"):
        MotorsConfig(controller_watchdog_ms=300).check_watchdog(0.25)
