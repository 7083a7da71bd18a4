"""Calibration errors recovered on rendered data with known truth (`mas calibrate`).

- ``extrinsics``: a checkerboard (320x240) and a ChArUco board (640x480) lying on the floor,
  rendered through a distorted lens from a camera yawed 1.5 deg, rolled -1 deg, pitched 34 deg
  and 2 cm off the centre line; errors of the recovered camera angles (deg) and position (mm),
  worst over seeds.
- ``level``: an inclinometer mounted backwards with a 1.5/-2 deg tilt and a 0.4/-0.3 deg bias,
  read (0.02 deg noise) on a floor sloping about 1.4 deg, in the four poses and in the quick
  two; the worst attitude error of the calibrated mapping over test attitudes up to 10 deg,
  and the error of the measured floor slope.
- ``time_offset``: synthetic drives (30 s, a robot rocking by +-0.5 deg, frames at 10 Hz,
  inclinometer at 100 Hz with 0.02 deg noise, 0.1 px row noise) with known delays; the error
  of the estimate (ms).

Run ``python -m bench.calibration_bench`` to print the JSON (about half a minute).
"""

from __future__ import annotations

import json
import math
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from mas.calibrate.extrinsics import Placement, calibrate_extrinsics, camera_angles_deg
from mas.calibrate.level import calibrate_level, reduce_pose
from mas.calibrate.synthetic import (
    FloorTargetRenderer,
    calibration_poses,
    device_reading,
    euler,
    floor_pose,
    write_pitching_drive,
)
from mas.calibrate.targets import TargetSpec, detect
from mas.calibrate.time_offset import estimate_delay
from mas.calibrate.time_offset_cmd import load_recording
from mas.config import MasConfig
from mas.inclinometer.attitude import DeviceAttitude
from mas.inclinometer.mount import Mount, MountConfig
from mas.perception.geometry import CameraIntrinsics, Extrinsics, default_sensor_head
from vehicle.frames import FloatArray, rotation

LENS = CameraIntrinsics(320, 240, 305.0, 303.0, 162.0, 117.0, (-0.12, 0.02, 0.001, -0.0005, 0.0))
ANGLES_DEG = (-1.0, 34.0, 1.5)
POSITION_M = (0.25, 0.02, 0.55)
MOUNT = MountConfig(
    roll_deg=1.5, pitch_deg=-2.0, yaw_deg=180.0, roll_offset_deg=0.4, pitch_offset_deg=-0.3
)
SEEDS = (0, 1, 2)


def _truth() -> Extrinsics:
    r = rotation(*(math.radians(a) for a in ANGLES_DEG))
    rows = tuple(tuple(float(v) for v in row) for row in r)
    return Extrinsics((rows[0], rows[1], rows[2]), POSITION_M)  # type: ignore[arg-type]


def extrinsics() -> dict[str, Any]:
    out: dict[str, Any] = {}
    cases = {
        "checkerboard_320": (TargetSpec("checkerboard", (7, 5), 0.05), LENS),
        "charuco_640": (TargetSpec("charuco", (7, 5), 0.05, 0.037), LENS.scaled(640, 480)),
    }
    for name, (spec, lens) in cases.items():
        renderer = FloorTargetRenderer(lens)
        angle_err, pos_err, rms, floor = [], [], [], []
        for seed in SEEDS:
            rng = np.random.default_rng(seed)
            placement = Placement((0.95, 0.03, 0.0), math.radians(-90))
            dets = [
                detect(spec, f"v{i}", renderer.render_target(spec, placement, _truth(), rng))
                for i in range(3)
            ]
            res = calibrate_extrinsics(lens, dets, placement)
            angle_err.append(np.abs(np.array(camera_angles_deg(res.extrinsics)) - ANGLES_DEG))
            pos_err.append(np.abs(res.extrinsics.t() - np.array(POSITION_M)) * 1e3)
            rms.append(res.rms_px)
            floor.append(res.floor_rms_mm)
        a, p = np.max(angle_err, axis=0), np.max(pos_err, axis=0)
        out[name] = {
            "roll_deg": round(float(a[0]), 3),
            "pitch_deg (theta_bc)": round(float(a[1]), 3),
            "yaw_deg": round(float(a[2]), 3),
            "x_mm (l_bc)": round(float(p[0]), 2),
            "y_mm": round(float(p[1]), 2),
            "z_mm (h_bc)": round(float(p[2]), 2),
            "reprojection_rms_px": round(float(np.mean(rms)), 3),
            "floor_rms_mm": round(float(np.mean(floor)), 2),
        }
    return out


def _readings(poses: dict[str, FloatArray], seed: int, names: list[str]) -> dict[str, Any]:
    rng = np.random.default_rng(seed)
    out = {}
    for k in names:
        a = device_reading(MOUNT, poses[k])
        samples = [
            DeviceAttitude(
                a.roll_rad + math.radians(rng.normal(0, 0.02)),
                a.pitch_rad + math.radians(rng.normal(0, 0.02)),
                a.yaw_rad,
            )
            for _ in range(250)  # 5 s at 50 Hz
        ]
        out[k] = reduce_pose(k, samples)
    return out


def level() -> dict[str, Any]:
    tests = [
        rotation(*(math.radians(v) for v in t))
        for t in [(0, 0, 0), (10, 0, 40), (0, -10, -70), (-8, 6, 120)]
    ]
    floor_truth = np.degrees(euler(floor_pose())[:2])
    out: dict[str, Any] = {}
    for name, names in (
        ("four_poses", ["level", "nose-up", "left-up", "turned"]),
        ("two_poses", ["level", "turned"]),
    ):
        worst, slope = 0.0, 0.0
        for seed in SEEDS:
            res = calibrate_level(
                _readings(calibration_poses(), seed, names), MountConfig(yaw_deg=180)
            )
            for r_wb in tests:
                roll, pitch = Mount(res.mount).to_body(device_reading(MOUNT, r_wb))
                t = euler(r_wb)
                worst = max(worst, math.degrees(max(abs(roll - t[0]), abs(pitch - t[1]))))
            slope = max(
                slope,
                float(
                    np.max(
                        np.abs(np.array([res.floor_roll_deg, res.floor_pitch_deg]) - floor_truth)
                    )
                ),
            )
        out[name] = {
            "attitude_error_deg": round(worst, 4),
            "floor_slope_error_deg": round(slope, 4),
        }
    naive = Mount(MountConfig(yaw_deg=180)).to_body(device_reading(MOUNT, floor_pose()))
    out["uncalibrated_level_reading_deg"] = round(
        math.degrees(max(abs(naive[0]), abs(naive[1]))), 3
    )
    return out


def time_offset() -> dict[str, Any]:
    head = default_sensor_head()
    errors = []
    with tempfile.TemporaryDirectory() as d:
        for seed in SEEDS:
            for delay in (-0.02, 0.0, 0.047, 0.12):
                path = Path(d) / f"drive_{seed}_{delay}.mcap"
                write_pitching_drive(path, head, imu_delay_s=delay, seed=seed)
                est = estimate_delay(*load_recording(path, MasConfig()))
                errors.append(abs(est.delay_s - delay) * 1e3)
    return {
        "runs": len(errors),
        "error_ms_median": round(float(np.median(errors)), 3),
        "error_ms_max": round(float(np.max(errors)), 3),
    }


def run() -> dict[str, Any]:
    return {"extrinsics": extrinsics(), "level": level(), "time_offset": time_offset()}


if __name__ == "__main__":
    print(json.dumps(run(), indent=2))
