"""Sensor faults in the simulated robot, end to end: a camera stall and an inclinometer unplug."""

import signal

import pytest

from tests.e2e.procs import DATA, truth_speeds, wait_for

pytestmark = pytest.mark.e2e


def test_camera_stall_and_inclinometer_unplug_stop_the_robot(procs, key):
    """Driving at 0.5 m/s: a 2 s camera stall (world t 3.5-5.5 s) stops the robot; after the
    operator re-enables from neutral it drives again; a 2 s inclinometer unplug (10.5-12.5 s)
    stops it again. The packets flag both faults."""
    scenario = DATA / "sensor-faults.toml"
    mas = procs.mas(scenario, key, record=True)
    rcs = procs.rcs_run(scenario, mas.port, key)
    assert wait_for(lambda: not rcs.alive(), 40.0)  # the script's 14 s
    mas.stop(signal.SIGTERM)
    cycles = mas.cycles()
    speeds = truth_speeds(cycles, world=True)

    def vmax(t0: float, t1: float) -> float:
        return max(v for t, v in speeds if t0 <= t <= t1)

    def vmin(t0: float, t1: float) -> float:
        return min(v for t, v in speeds if t0 <= t <= t1)

    trace = [
        (round(c["truth"]["t_s"], 2), round(c["truth"]["v_mps"], 3), c.get("fault_names"))
        for c in cycles
        if c.get("truth") and c["truth"].get("t_s") is not None
    ]
    assert vmax(0.0, 3.5) > 0.3, trace  # driving before the stall
    assert vmin(3.5, 6.0) < 0.005, trace  # stopped by the camera stall
    assert vmax(7.5, 10.5) > 0.3, trace  # re-enabled from neutral, driving again
    assert vmin(10.5, 14.0) < 0.005, trace  # stopped by the inclinometer unplug (latched)
    names = [n for c in cycles for n in c.get("fault_names", [])]
    assert "CAMERA_STALE" in names or "CAMERA_FAULT" in names
    assert "IMU_STALE" in names or "IMU_FAULT" in names
