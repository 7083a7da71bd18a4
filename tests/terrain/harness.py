"""Ground-truth harness for terrain prediction: a kinematic vehicle on a heightmap.

The vehicle's true attitude at any (x, y, yaw) is the rigid-track resting pose on the heightmap
(vehicle.pose.resting_pose, sampled under both track centre lines); the laser line is ray cast
(sim.laser_raycast) from that true pose, kept where the camera sees it and inside the image, and
expressed in {B}. The inclinometer reads the true attitude (plus optional noise). A prediction
made at path distance s for a distance d ahead is compared with the true resting pose where the
vehicle actually is when its odometry reads s + d.

Ray casting takes ~10 ms per frame, so runs are cached per process.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mas.perception.geometry import (
    DEFAULT_CAMERA_POSITION_M,
    DEFAULT_LASER_GROUND_HIT_M,
    DEFAULT_LASER_ORIGIN_M,
    default_sensor_head,
)
from sim.heightmap import Heightmap
from sim.laser_raycast import LaserFan, cast_laser
from vehicle.frames import rotation, world_to_body
from vehicle.params import VehicleParams
from vehicle.pose import resting_pose, track_sample_offsets

FloatArray = NDArray[np.float64]
PARAMS = VehicleParams()
RES = 0.02
TRACK_X = track_sample_offsets(PARAMS.track_length_m, 0.01)
HALF_W = PARAMS.track_width_m / 2.0
T_S = 0.1
LINE_POINTS = 320


# ----------------------------------------------------------------------------- terrains


def _grid(
    x0: float = -3.0, x1: float = 9.0, y0: float = -5.0, y1: float = 5.0
) -> tuple[FloatArray, FloatArray, tuple[float, float]]:
    xs = np.arange(x0, x1 + RES / 2, RES)
    ys = np.arange(y0, y1 + RES / 2, RES)
    gx, gy = np.meshgrid(xs, ys)
    return gx, gy, (x0, y0)


def _box(
    gx: FloatArray, gy: FloatArray, centre: tuple[float, float], size: tuple[float, float], h: float
) -> FloatArray:
    inside = (np.abs(gx - centre[0]) <= size[0] / 2) & (np.abs(gy - centre[1]) <= size[1] / 2)
    return np.where(inside, h, 0.0)


def _smooth_ramp(u: FloatArray, start: float, length: float, rise: float) -> FloatArray:
    return rise * np.clip((u - start) / length, 0.0, 1.0)


def make_terrain(kind: str) -> Heightmap:
    """Named test terrains (all start flat around the origin, the start pose)."""
    gx, gy, origin = _grid()
    if kind == "flat":
        z = np.zeros_like(gx)
    elif kind == "ramp":  # 12 degrees up from x = 2, a 0.4 m plateau-free climb, then level
        z = _smooth_ramp(gx, 2.0, 1.9, 1.9 * math.tan(math.radians(12)))
    elif kind == "ramp_down":
        z = -_smooth_ramp(gx, 2.0, 1.9, 1.9 * math.tan(math.radians(12)))
    elif kind == "side_slope":  # rises to the left, 12 degrees, from x = 1.8 on
        blend = np.clip((gx - 1.8) / 0.6, 0.0, 1.0)
        z = blend * gy * math.tan(math.radians(12))
    elif kind == "step":  # a 5 cm step up at x = 2.5
        z = np.where(gx >= 2.5, 0.05, 0.0)
    elif kind == "rock_left":  # a 8 cm rock under the left track only
        z = _box(gx, gy, (2.6, HALF_W), (0.20, 0.16), 0.08)
    elif kind == "rock_right":
        z = _box(gx, gy, (2.6, -HALF_W), (0.20, 0.16), 0.08)
    elif kind == "bumps":  # rolling bumps and a side slope, for turning runs
        r = np.hypot(gx, gy)
        blend = np.clip((r - 1.4) / 0.4, 0.0, 1.0)  # flat beyond the first line (assumption 2)
        z = blend * (
            0.06 * np.sin(2 * np.pi * gx / 1.6) * np.sin(2 * np.pi * gy / 1.3)
            + 0.10 * np.sin(2 * np.pi * (gx + gy) / 3.0)
        )
    else:
        raise ValueError(f"unknown terrain {kind!r}")
    return Heightmap(np.asarray(z, dtype=np.float64), RES, origin)


# ----------------------------------------------------------------------------- truth


def true_pose(
    hm: Heightmap, x: float | FloatArray, y: float | FloatArray, yaw: float | FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(roll, pitch, z) of the resting vehicle at horizontal pose(s) (x, y, yaw)."""
    xa, ya, wa = np.broadcast_arrays(*(np.atleast_1d(np.asarray(v, float)) for v in (x, y, yaw)))
    c, s = np.cos(wa)[:, None], np.sin(wa)[:, None]
    ax = xa[:, None] + c * TRACK_X
    ay = ya[:, None] + s * TRACK_X
    zl = hm.sample(ax - s * HALF_W, ay + c * HALF_W)
    zr = hm.sample(ax + s * HALF_W, ay - c * HALF_W)
    p = resting_pose(TRACK_X, zl, zr, HALF_W)
    return p.roll_rad, p.pitch_rad, p.z_m


# ----------------------------------------------------------------------------- runs


@dataclass(frozen=True)
class Frame:
    t_s: float
    s_m: float  # odometry path distance so far
    x_m: float  # true horizontal pose
    y_m: float
    yaw_rad: float
    roll_rad: float  # true attitude
    pitch_rad: float
    v_mps: float
    omega_rad_s: float
    points_b: FloatArray  # (320, 3), NaN where the camera sees no line


FAN = LaserFan(
    origin_b=DEFAULT_LASER_ORIGIN_M,
    central_dir_b=(
        DEFAULT_LASER_GROUND_HIT_M - DEFAULT_LASER_ORIGIN_M[0],
        0.0,
        -DEFAULT_LASER_ORIGIN_M[2],
    ),
    fan_deg=60.0,
    rays=LINE_POINTS,
    max_range_m=4.0,
    step_m=0.02,
)
HEAD = default_sensor_head()


def laser_points_b(hm: Heightmap, r_wb: FloatArray, origin_w: FloatArray) -> FloatArray:
    hits = cast_laser(hm, FAN, r_wb, origin_w, np.asarray(DEFAULT_CAMERA_POSITION_M))
    pts = world_to_body(hits.points_w, r_wb, origin_w)
    _, _, inside = HEAD.project(pts)
    pts[~(hits.visible & inside)] = np.nan
    return pts


@functools.lru_cache(maxsize=32)
def drive(
    kind: str,
    v_mps: float,
    omega_dps: float,
    duration_s: float,
    ramp_up_s: float = 0.0,
) -> tuple[Frame, ...]:
    """Drive at (v, omega) from the origin (facing +x) for ``duration_s``, one frame per T_s.

    ``ramp_up_s`` > 0 starts from standing and accelerates linearly to v over that time.
    """
    hm = make_terrain(kind)
    w = math.radians(omega_dps)
    x = y = yaw = 0.0
    s = 0.0
    frames = []
    n = round(duration_s / T_S) + 1
    for k in range(n):
        t = k * T_S
        v = v_mps * min(1.0, t / ramp_up_s) if ramp_up_s > 0 else v_mps
        roll, pitch, z = (float(a[0]) for a in true_pose(hm, x, y, yaw))
        r_wb = rotation(roll, pitch, yaw)
        pts = laser_points_b(hm, r_wb, np.array([x, y, z]))
        frames.append(Frame(t, s, x, y, yaw, roll, pitch, v, w, pts))
        # advance with many small steps: the track speed is along the slope
        sub = 10
        for _ in range(sub):
            dt = T_S / sub
            _, p_now, _ = (float(a[0]) for a in true_pose(hm, x, y, yaw))
            dh = v * dt * math.cos(p_now)
            x += dh * math.cos(yaw + 0.5 * w * dt)
            y += dh * math.sin(yaw + 0.5 * w * dt)
            yaw += w * dt
            s += v * dt
    return tuple(frames)


def future_truth(
    hm: Heightmap, frames: tuple[Frame, ...], s_target: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """True (roll, pitch) where odometry reads ``s_target`` (NaN beyond the run)."""
    s = np.array([f.s_m for f in frames])
    xs = np.array([f.x_m for f in frames])
    ys = np.array([f.y_m for f in frames])
    ws = np.unwrap(np.array([f.yaw_rad for f in frames]))
    inside = (s_target >= s[0]) & (s_target <= s[-1])
    st = np.where(inside, s_target, s[0])
    roll, pitch, _ = true_pose(hm, np.interp(st, s, xs), np.interp(st, s, ys), np.interp(st, s, ws))
    return np.where(inside, roll, np.nan), np.where(inside, pitch, np.nan)


def with_noise(
    frames: tuple[Frame, ...], point_std_m: float, attitude_std_deg: float, seed: int = 1
) -> tuple[Frame, ...]:
    rng = np.random.default_rng(seed)
    out = []
    for f in frames:
        pts = f.points_b + rng.normal(0.0, point_std_m, f.points_b.shape)
        sd = math.radians(attitude_std_deg)
        out.append(
            Frame(
                f.t_s,
                f.s_m,
                f.x_m,
                f.y_m,
                f.yaw_rad,
                f.roll_rad + rng.normal(0.0, sd),
                f.pitch_rad + rng.normal(0.0, sd),
                f.v_mps,
                f.omega_rad_s,
                pts,
            )
        )
    return tuple(out)


def stats_deg(errors_rad: FloatArray) -> dict[str, float]:
    e = np.abs(np.degrees(errors_rad[np.isfinite(errors_rad)]))
    if e.size == 0:
        return {"n": 0, "median": math.nan, "p95": math.nan, "max": math.nan}
    return {
        "n": int(e.size),
        "median": float(np.median(e)),
        "p95": float(np.percentile(e, 95)),
        "max": float(e.max()),
    }
