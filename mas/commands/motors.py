"""``mas motors``: connect to the track motor controller and report its state (read-only).

For commissioning: checks the port, permissions, baud rate and firmware, applies the same
configuration as the daemon (^RWD, ^MAC, ^MDEC, zero speed) and prints the fault flags and
measured speeds. It never commands anything but zero. Exit status: 0 ready and no fault
flags, 1 fault flags set or a read failed, 2 cannot connect (one line naming the fix).
"""

from __future__ import annotations

import argparse
import asyncio
import json
from dataclasses import replace

from common.cli import UsageError, add_log_format
from common.logs import configure
from mas.config import load_mas_config
from mas.motors import create_driver
from mas.motors.base import MotorDriver, MotorError
from mas.motors.config import MotorsConfig

HOST_WATCHDOG_S = 0.25  # the MAS command watchdog default (DESIGN.md §5)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", help="MAS config file (default: built-in defaults)")
    parser.add_argument("--port", help="serial device, overriding [motors] port")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument(
        "--emulate",
        action="store_true",
        help="talk to the built-in RoboteQ emulator on a pty instead (try it without hardware)",
    )
    add_log_format(parser)


def run(args: argparse.Namespace) -> int:
    configure(args.log_format, args.log_level)
    cfg = load_mas_config(args.config)
    motors = cfg.motors if args.port is None else replace(cfg.motors, port=args.port)
    if motors.backend != "roboteq":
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
            flags = await driver.read_faults()
            speeds = await driver.read_speeds()
            status = driver.status
        finally:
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
    ok = flags is not None and not flags and speeds is not None
    return 0 if ok else 1
