"""Benchmark: one terrain-model update (``full`` and ``paper``) with a realistic 320-point line.

Frames are prepared first (not timed): a kinematic vehicle drives a bumpy side slope on an arc,
the laser line is ray cast from its true resting pose (sim.laser_raycast) and expressed in {B}.
Then each model's ``update`` is timed per call, over several passes of the recorded frames.

``run()`` returns {"terrain_update_us": median full-mode update, "paper_update_us": ...,
"line_points": 320, ...}; ``python -m bench.terrain_bench`` prints it as JSON.
"""

from __future__ import annotations

import json
import math
import time

import numpy as np
from numpy.typing import NDArray

from mas.perception.geometry import (
    DEFAULT_CAMERA_POSITION_M,
    DEFAULT_LASER_GROUND_HIT_M,
    DEFAULT_LASER_ORIGIN_M,
    default_sensor_head,
)
from mas.terrain import FullTerrainModel, PaperTerrainModel, TerrainConfig
from sim.heightmap import Heightmap
from sim.laser_raycast import LaserFan, cast_laser
from vehicle.frames import rotation, world_to_body
from vehicle.params import VehicleParams
from vehicle.pose import resting_pose, track_sample_offsets

FloatArray = NDArray[np.float64]
LINE_POINTS = 320
T_S = 0.1


def _terrain() -> Heightmap:
    res = 0.02
    xs = np.arange(-3.0, 9.0, res)
    ys = np.arange(-5.0, 5.0, res)
    gx, gy = np.meshgrid(xs, ys)
    z = 0.05 * np.sin(2 * np.pi * gx / 1.6) * np.sin(2 * np.pi * gy / 1.3) + 0.15 * gy
    return Heightmap(z, res, (-3.0, -5.0))


def _frames(n: int) -> list[tuple[float, FloatArray, float, float, float, float]]:
    """(t, points_b, v, omega, roll, pitch) for n cycles on an arc."""
    p = VehicleParams()
    hm = _terrain()
    fan = LaserFan(
        origin_b=DEFAULT_LASER_ORIGIN_M,
        central_dir_b=(
            DEFAULT_LASER_GROUND_HIT_M - DEFAULT_LASER_ORIGIN_M[0],
            0.0,
            -DEFAULT_LASER_ORIGIN_M[2],
        ),
        rays=LINE_POINTS,
    )
    head = default_sensor_head()
    tx = track_sample_offsets(p.track_length_m, 0.01)
    hw = p.track_width_m / 2
    v, w = 0.6, math.radians(15.0)
    x = y = yaw = 0.0
    out = []
    for k in range(n):
        c, s = math.cos(yaw), math.sin(yaw)
        ax, ay = x + c * tx, y + s * tx
        pose = resting_pose(
            tx, hm.sample(ax - s * hw, ay + c * hw), hm.sample(ax + s * hw, ay - c * hw), hw
        )
        roll, pitch, z = float(pose.roll_rad), float(pose.pitch_rad), float(pose.z_m)
        r_wb = rotation(roll, pitch, yaw)
        origin = np.array([x, y, z])
        hits = cast_laser(hm, fan, r_wb, origin, np.asarray(DEFAULT_CAMERA_POSITION_M))
        pts = world_to_body(hits.points_w, r_wb, origin)
        pts[~(hits.visible & head.project(pts)[2])] = np.nan
        out.append((k * T_S, pts, v, w, roll, pitch))
        x += v * T_S * math.cos(pitch) * math.cos(yaw + 0.5 * w * T_S)
        y += v * T_S * math.cos(pitch) * math.sin(yaw + 0.5 * w * T_S)
        yaw += w * T_S
    return out


def _time(model_factory, frames, passes: int) -> list[float]:  # type: ignore[no-untyped-def]
    times: list[float] = []
    for rep in range(passes):
        model = model_factory()
        t0 = rep * 1000.0
        for t, pts, v, w, roll, pitch in frames:
            start = time.perf_counter()
            model.update(t0 + t, pts, v, w, roll, pitch)
            times.append(time.perf_counter() - start)
    return times


def run(cycles: int = 40, passes: int = 5) -> dict[str, float | int]:
    frames = _frames(cycles)
    p = VehicleParams()
    full = _time(
        lambda: FullTerrainModel(p, TerrainConfig(), compensation_tau_s=1.0), frames, passes
    )
    paper = _time(lambda: PaperTerrainModel(p), frames, passes)
    warm = cycles // 4  # skip start-up cycles (empty history) in the figures
    full_us = np.array(full).reshape(passes, cycles)[:, warm:].ravel() * 1e6
    paper_us = np.array(paper).reshape(passes, cycles)[:, warm:].ravel() * 1e6
    return {
        "terrain_update_us": round(float(np.median(full_us)), 1),
        "terrain_update_p95_us": round(float(np.percentile(full_us, 95)), 1),
        "paper_update_us": round(float(np.median(paper_us)), 1),
        "line_points": LINE_POINTS,
        "samples": int(full_us.size),
    }


if __name__ == "__main__":
    print(json.dumps(run()))
