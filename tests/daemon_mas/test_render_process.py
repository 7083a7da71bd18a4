"""Loopback's renderer process: the same frames as rendering in-process, and a dead child is a
camera stall, never an exception in the capture thread; the daemon freezes its start-up objects."""

from __future__ import annotations

import gc
from pathlib import Path

import numpy as np

from mas.daemon.render_process import RenderProcess
from mas.perception.geometry import default_sensor_head
from sim.render import LaserRenderer
from sim.scenario import load_scenario
from sim.world import SimWorld
from tests.daemon_mas.conftest import running_daemon, write_scenario


def test_child_renders_what_the_world_renders(tmp_path: Path) -> None:
    """For the same scenario, seed, head and poses the child's frames equal in-process ones."""
    scenario = load_scenario(write_scenario(tmp_path))
    head = default_sensor_head(scenario.render.width_px, scenario.render.height_px)
    world = SimWorld(scenario, render=False)
    local = LaserRenderer(scenario.terrain, scenario.render, seed=scenario.seed)
    local.head = head
    rp = RenderProcess(scenario, head)
    try:
        for _ in range(3):
            world.drive(0.5, 0.2, 0.1)
            image = rp.render(world.state)
            assert image is not None and image.shape == (240, 320)
            assert np.array_equal(image, local.render(world.state).image)
    finally:
        rp.close()
    assert not rp.alive


def test_a_dead_child_stalls_the_camera(tmp_path: Path) -> None:
    """Once the child has died, render returns None and says why; it never raises."""
    scenario = load_scenario(write_scenario(tmp_path))
    head = default_sensor_head(scenario.render.width_px, scenario.render.height_px)
    world = SimWorld(scenario, render=False)
    rp = RenderProcess(scenario, head)
    try:
        assert rp.render(world.state) is not None
        rp._proc.kill()
        rp._proc.join(5)
        assert rp.render(world.state) is None
        assert rp.failed is not None and not rp.alive
        assert rp.render(world.state) is None
    finally:
        rp.close()


async def test_daemon_freezes_its_start_up_objects(flat_scenario: Path, key_file: Path) -> None:
    """Once ready, the daemon's start-up objects are frozen out of the garbage collector's scans."""
    gc.unfreeze()
    async with running_daemon(flat_scenario, key_file) as d:
        assert d.ready.is_set()
        assert gc.get_freeze_count() > 0
    gc.unfreeze()
