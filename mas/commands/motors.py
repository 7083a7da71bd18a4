"""``mas motors``: connect to the track motor controller and report its state.

For commissioning: checks the port, permissions, baud rate and firmware, applies the same
configuration as the daemon (^RWD, ^MAC, ^MDEC, zero speed) and prints the fault flags and
measured speeds. By default it commands nothing but zero. ``--spin RPM --tracks-lifted``
turns each track alone for a moment (left, then right) so channel mapping and directions
can be checked; it keeps the controller's watchdog fed while spinning and always ends with
a zero command. Exit status: 0 ready and no fault flags, 1 fault flags set or a read
failed, 2 cannot connect or bad arguments (one line naming the fix).
"""

from __future__ import annotations

import argparse
import asyncio
import json
import math
from dataclasses import asdict, dataclass, replace

from common.cli import UsageError, add_log_format
from common.logs import configure
from mas.config import load_mas_config
from mas.motors import create_driver
from mas.motors.base import MotorDriver, MotorError
from mas.motors.config import MotorsConfig

HOST_WATCHDOG_S = 0.25  # the MAS command watchdog default (DESIGN.md §5)
SPIN_LIMIT = 0.2  # --spin may use at most this fraction of max_rpm
SPIN_PERIOD_S = 0.1


@dataclass
class SpinResult:
    track: str
    channel: int
    commanded_rpm: float
    measured_rpm: tuple[float, float] | None  # (left, right) just before stopping


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", help="MAS config file (default: built-in defaults)")
    parser.add_argument("--port", help="serial device, overriding [motors] port")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument(
        "--emulate",
        action="store_true",
        help="talk to the built-in RoboteQ emulator on a pty instead (try it without hardware)",
    )
    parser.add_argument(
        "--spin",
        type=float,
        metavar="RPM",
        help="turn the left, then the right track alone at this motor RPM (needs --tracks-lifted)",
    )
    parser.add_argument(
        "--seconds", type=float, default=2.0, help="spin time per track (default 2)"
    )
    parser.add_argument(
        "--tracks-lifted",
        action="store_true",
        help="confirm the tracks are off the ground, so --spin cannot move the robot",
    )
    add_log_format(parser)


def run(args: argparse.Namespace) -> int:
    configure(args.log_format, args.log_level)
    cfg = load_mas_config(args.config)
    motors = cfg.motors if args.port is None else replace(cfg.motors, port=args.port)
    if args.spin is not None:
        limit = SPIN_LIMIT * motors.max_rpm
        if not args.tracks_lifted:
            raise UsageError("--spin moves the tracks; lift the robot and add --tracks-lifted")
        if not (math.isfinite(args.spin) and 0 < abs(args.spin) <= limit):
            raise UsageError(
                f"--spin must be non-zero and at most {limit:.0f} RPM (20% of max_rpm)"
            )
        if not (math.isfinite(args.seconds) and 0 < args.seconds <= 10):
            raise UsageError("--seconds must lie in (0, 10]")
    if motors.backend != "roboteq" and not args.emulate:
        raise UsageError(
            f"[motors] backend is {motors.backend!r}; this tool talks to a RoboteQ controller. "
            'Set backend = "roboteq" or pass --emulate'
        )
    return asyncio.run(_report(motors, cfg.vehicle.track_width_m, args))


async def _report(motors: MotorsConfig, track_width_m: float, args: argparse.Namespace) -> int:
    emulator = None
    if args.emulate:
        from sim.emulators.motor_controller import PtyMotorController

        emulator = PtyMotorController()
        await emulator.start()
        motors = replace(motors, port=emulator.port)
    try:
        try:
            driver: MotorDriver = create_driver(
                motors, track_width_m=track_width_m, host_watchdog_s=HOST_WATCHDOG_S
            )
        except ValueError as e:
            raise UsageError(f"[motors] {e}") from None
        try:
            await driver.open()
        except MotorError as e:
            raise UsageError(str(e)) from None
        try:
            spins = await _spin(driver, motors, args) if args.spin is not None else []
            flags = await driver.read_faults()
            speeds = await driver.read_speeds()
            status = driver.status
        finally:
            await driver.stop()
            await driver.close()
    finally:
        if emulator is not None:
            await emulator.close()
    geometry = motors.geometry(track_width_m)
    faults = [str(f.name).lower() for f in flags] if flags else []
    result = {
        "port": motors.port,
        "firmware": status.firmware,
        "state": status.state.value,
        "echo": status.echo_active,
        "fault_flags": int(flags) if flags is not None else None,
        "faults": faults,
        "speeds_rpm": list(speeds) if speeds is not None else None,
        "measured_v_mps": geometry.twist(*speeds)[0] if speeds is not None else None,
        "controller_watchdog_ms": motors.controller_watchdog_ms,
        "errors": status.errors,
        "spin": [asdict(spin) for spin in spins],
    }
    if args.json:
        print(json.dumps(result))
    else:
        print(
            f"motor controller on {motors.port}: {status.state.value}, firmware {status.firmware!r}"
        )
        print(f"  fault flags: {', '.join(faults) or 'none'}")
        if speeds is not None:
            print(f"  measured speed: left {speeds[0]:+.0f} rpm, right {speeds[1]:+.0f} rpm")
        print(
            f"  serial watchdog ^RWD {motors.controller_watchdog_ms} ms, echo {'on' if status.echo_active else 'off'}"
        )
        for spin in spins:
            seen = (
                "no readback"
                if spin.measured_rpm is None
                else f"measured left {spin.measured_rpm[0]:+.0f}, right {spin.measured_rpm[1]:+.0f} rpm"
            )
            print(
                f"  {spin.track} track, channel {spin.channel}: commanded "
                f"{spin.commanded_rpm:+.0f} rpm; {seen}. It should move FORWARD; if it moved "
                f"backwards set {spin.track}_direction = -1, if the other track moved swap "
                "left_channel and right_channel"
            )
    ok = flags is not None and not flags and speeds is not None
    ok = ok and all(spin.measured_rpm is not None for spin in spins)
    return 0 if ok else 1


async def _spin(
    driver: MotorDriver, motors: MotorsConfig, args: argparse.Namespace
) -> list[SpinResult]:
    """Turn each track alone for args.seconds, re-sending the command every 100 ms."""
    results: list[SpinResult] = []
    for track, channel in (("left", motors.left_channel), ("right", motors.right_channel)):
        rpm = motors.left_direction * args.spin if track == "left" else 0.0
        rpm_r = motors.right_direction * args.spin if track == "right" else 0.0
        loop = asyncio.get_running_loop()
        end = loop.time() + args.seconds
        measured: tuple[float, float] | None = None
        try:
            while loop.time() < end:
                if not await driver.set_speeds(rpm, rpm_r):
                    break
                await asyncio.sleep(SPIN_PERIOD_S)
            measured = await driver.read_speeds()
        finally:
            await driver.stop()
        await asyncio.sleep(0.5)  # let it run down before the other track
        results.append(SpinResult(track, channel, rpm or rpm_r, measured))
    return results
