"""Rendered calibration scenes with known truth, written as files for the CLI tests."""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np

from common.config import to_mapping
from mas.calibrate.extrinsics import Placement
from mas.calibrate.synthetic import FloorTargetRenderer
from mas.calibrate.targets import TargetSpec
from mas.calibrate.toml_writer import dumps_table
from mas.perception.geometry import CameraIntrinsics, Extrinsics, SensorHead, default_sensor_head
from mas.perception.sensor_head import SensorHeadConfig
from vehicle.frames import rotation

TRUE_LENS = CameraIntrinsics(
    width_px=320,
    height_px=240,
    fx_px=305.0,
    fy_px=303.0,
    cx_px=162.0,
    cy_px=117.0,
    distortion=(-0.12, 0.02, 0.001, -0.0005, 0.0),
)
# a camera a little off eq 6's special case: yawed, rolled and off the centre line
TRUE_ANGLES_DEG = (-1.0, 34.0, 1.5)  # roll, pitch (theta_bc), yaw
TRUE_POSITION_M = (0.25, 0.02, 0.55)


def true_extrinsics() -> Extrinsics:
    r = rotation(*(math.radians(a) for a in TRUE_ANGLES_DEG))
    rows = tuple(tuple(float(v) for v in row) for row in r)
    return Extrinsics((rows[0], rows[1], rows[2]), TRUE_POSITION_M)  # type: ignore[arg-type]


def true_head() -> SensorHead:
    """The true lens and camera pose, with the default laser sheet re-aimed from the true pose."""
    base = default_sensor_head()
    return SensorHead(TRUE_LENS, true_extrinsics(), base.laser)


def config_text(head: SensorHead, extra: str = "") -> str:
    """A MAS config holding ``head`` as its [sensor_head] (what earlier calibration wrote)."""
    section = dumps_table(
        "sensor_head",
        to_mapping(SensorHeadConfig(head.intrinsics, head.extrinsics, head.laser)),
    )
    return "# test robot\n[vehicle]\ncg_height_m = 0.65\n\n" + extra + section


def render_target_images(
    directory: Path,
    spec: TargetSpec,
    placement: Placement,
    *,
    count: int = 3,
    width_px: int = 320,
    seed: int = 0,
    mirror: bool = False,
) -> list[Path]:
    lens = TRUE_LENS.scaled(width_px, width_px * 3 // 4) if width_px != 320 else TRUE_LENS
    renderer = FloorTargetRenderer(lens)
    rng = np.random.default_rng(seed)
    directory.mkdir(parents=True, exist_ok=True)
    paths = []
    for i in range(count):
        img = renderer.render_target(spec, placement, true_extrinsics(), rng, mirror=mirror)
        p = directory / f"target_{i:02d}.png"
        cv2.imwrite(str(p), img)
        paths.append(p)
    return paths
