"""The sans-IO core never imports I/O libraries (DESIGN.md §2)."""

import subprocess
import sys

# Pure packages and modules: extend this list as cores land.
CORE_MODULES = [
    "vehicle",
    "vehicle.pose",
    "vehicle.prediction",
    "vehicle.frames",
    "common.config",
    "mas.perception.geometry",
    "sim.heightmap",
    "sim.laser_raycast",
    "rcs.input.script",
    "mas.motors",
    "mas.motors.codec",
    "mas.motors.kinematics",
    "mas.motors.config",
    "sim.emulators.roboteq_model",
    "protocol.messages",
    "protocol.errors",
    "protocol.auth",
    "protocol.codec",
    "protocol.fields",
    "protocol.config",
    "protocol.session",
    "protocol.wiresize",
    "protocol.events",
    "protocol.stats",
    "protocol.link",
    "protocol.faults",
    "protocol.virtualnet",
    "vehicle.limits",
    "vehicle.tables",
    "vehicle.inclinometer",
    "rcs.supervisor",
    "rcs.haptics",
    "rcs.haptics.ffeffect",
    "rcs.input.joystick",
    "rcs.input.keyboard",
    "rcs.input.config",
    "sim.terrain_features",
    "sim.scenario",
    "sim.vehicle",
    "sim.tilt_sensor",
    "sim.referee",
    "sim.render",
    "sim.record",
    "sim.report",
    "sim.drive",
    "sim.world",
    "sim.families",
    "sim.toml_writer",
    "mas.inclinometer",
    "mas.inclinometer.gx1",
    "mas.inclinometer.mip",
    "mas.inclinometer.framing",
    "mas.inclinometer.mount",
    "mas.inclinometer.config",
    "mas.terrain",
    "mas.terrain.full",
    "mas.terrain.paper",
    "mas.terrain.selection",
    "mas.terrain.grid",
    "mas.terrain.mapping",
    "mas.perception.laser_line",
    "mas.perception.synthetic",
    "mas.perception.sensor_head",
    "mas.perception.triangulation",
    "mas.perception.calibration",
    "mas.calibrate.toml_writer",
    "mas.safety",
    "mas.safety.config",
    "mas.safety.reasons",
    "mas.safety.clamp",
    "mas.safety.cutoff",
    "mas.safety.guard",
    "mas.calibrate.level",
    "mas.calibrate.time_offset",
    "mas.calibrate.flat_check",
    "mas.calibrate.sync_config",
    "mas.daemon",
    "mas.daemon.config",
    "mas.daemon.samples",
    "mas.daemon.budget",
    "mas.daemon.report",
    "rcs.core",
    "rcs.daemon.status",
    "rcs.daemon.accounting",
    "rcs.daemon.cycle_record",
    "rcs.daemon.demo_report",
    "common.jit",
    "vehicle.kernels",
    "sim.kernels",
]
FORBIDDEN = ["asyncio", "socket", "serial", "cv2", "evdev", "selectors"]


def test_core_imports_no_io():
    """Importing the core modules in a fresh interpreter loads none of the I/O libraries."""
    code = (
        "import sys\n"
        f"for m in {CORE_MODULES!r}: __import__(m)\n"
        f"print(','.join(m for m in {FORBIDDEN!r} if m in sys.modules))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout.strip()
    assert out == "", f"core modules pulled in: {out}"
