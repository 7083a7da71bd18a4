"""SimWorld: the per-cycle calls a runner makes, with the scenario's faults applied."""

from pathlib import Path

import numpy as np
import pytest

from sim.scenario import load_scenario
from sim.world import SimWorld

LIBRARY = Path(__file__).resolve().parents[2] / "sim" / "scenarios"


def _run_until(world: SimWorld, t: float) -> None:
    while world.now < t - 1e-9:
        world.drive(0.5, 0.0, 0.1)


def _inputs(world: SimWorld) -> tuple[bool, bool, bool]:
    """(camera frame present, inclinometer reading present, link up) now."""
    return world.camera_frame() is not None, world.inclinometer() is not None, world.link_up


def test_faults_gate_the_sensors_and_the_link():
    """During camera_stall, imu_unplug and link_drop the matching input is missing, then back."""
    world = SimWorld(load_scenario(LIBRARY / "faults-flat.toml"))
    assert _inputs(world) == (True, True, True)
    _run_until(world, 3.2)
    assert _inputs(world) == (False, True, True)
    _run_until(world, 4.1)
    assert _inputs(world) == (True, True, True)
    _run_until(world, 6.3)
    assert _inputs(world) == (True, False, True)
    _run_until(world, 8.8)
    assert _inputs(world) == (True, True, False)
    assert world.faults() == frozenset({"link_drop"})
    _run_until(world, 9.6)
    assert _inputs(world) == (True, True, True) and world.faults() == frozenset()


def test_frames_follow_the_vehicle():
    """The camera frame changes as the vehicle drives (the line moves over the rough ground)."""
    world = SimWorld(load_scenario(LIBRARY / "benign-hills.toml"))
    a = world.camera_frame()
    world.drive(0.7, 0.0, 1.0)
    b = world.camera_frame()
    assert a is not None and b is not None
    assert not np.allclose(a.truth_rows, b.truth_rows, equal_nan=True)


def test_turnover_ends_the_world():
    """After tip onset the world has ended, its state is the tip state, and driving is refused."""
    world = SimWorld(load_scenario(LIBRARY / "side-slope-nogo.toml"), render=False)
    while not world.ended:
        world.drive(0.6, 0.0, 0.1)
    assert world.end_reason == "turnover"
    out = world.finish("duration")
    assert out.end_reason == "turnover" and out.turnover_kind == "roll_right"
    assert out.duration_s == pytest.approx(world.state.t_s) == pytest.approx(out.turnover_t_s)
    with pytest.raises(RuntimeError, match="ended"):
        world.drive(0.0, 0.0, 0.1)
