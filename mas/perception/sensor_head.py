"""The ``[sensor_head]`` config section: camera intrinsics, camera pose in {B}, laser plane in {C}.

Written by ``mas calibrate`` and read by the MAS to triangulate laser pixels. Without the
section the MAS uses :func:`mas.perception.geometry.default_sensor_head` (the simulator's
head), which is right only for the simulated robot. In TOML::

    [sensor_head.intrinsics]
    width_px = 320              # the resolution the calibration was made at
    height_px = 240
    fx_px = 300.0
    fy_px = 300.0
    cx_px = 159.5               # principal point, pixel centres from 0
    cy_px = 119.5
    distortion = [0.0, 0.0, 0.0, 0.0, 0.0]   # OpenCV k1, k2, p1, p2, k3

    [sensor_head.extrinsics]    # p_B = rotation @ p_C + translation_m
    rotation = [[0.829, 0.0, 0.559], [0.0, 1.0, 0.0], [-0.559, 0.0, 0.829]]
    translation_m = [0.25, 0.0, 0.55]

    [sensor_head.laser]         # the sheet in {C}: normal . p = offset_m
    normal = [0.268, 0.0, -0.963]
    offset_m = 0.269
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from mas.perception.geometry import (
    CameraIntrinsics,
    Extrinsics,
    LaserPlane,
    SensorHead,
    default_sensor_head,
)

ROTATION_TOLERANCE = 1e-6


def _default_head() -> SensorHead:
    return default_sensor_head()


@dataclass(frozen=True)
class SensorHeadConfig:
    intrinsics: CameraIntrinsics = field(default_factory=lambda: _default_head().intrinsics)
    extrinsics: Extrinsics = field(default_factory=lambda: _default_head().extrinsics)
    laser: LaserPlane = field(default_factory=lambda: _default_head().laser)

    def __post_init__(self) -> None:
        r = self.extrinsics.r()
        if not np.all(np.isfinite(r)) or not _is_rotation(r):
            raise ValueError(
                "extrinsics.rotation: not a proper rotation matrix (rows must be orthonormal "
                "and the determinant +1); copy the matrix from `mas calibrate` exactly"
            )
        if not all(math.isfinite(v) for v in self.extrinsics.translation_m):
            raise ValueError("extrinsics.translation_m: must be finite; measure the camera mount")
        k = self.intrinsics
        if not all(math.isfinite(v) for v in (k.cx_px, k.cy_px, *k.distortion)):
            raise ValueError("intrinsics: cx_px, cy_px and distortion must be finite numbers")
        if not math.isfinite(self.laser.offset_m):
            raise ValueError("laser.offset_m: must be finite; re-run `mas calibrate laser-plane`")

    def head(self) -> SensorHead:
        return SensorHead(self.intrinsics, self.extrinsics, self.laser)

    def head_for(self, width_px: int, height_px: int) -> SensorHead:
        """The head for frames of this size: the same lens, intrinsics scaled to the resolution.

        Raises ValueError when the aspect ratio differs (a different crop, not a scaling).
        """
        k = self.intrinsics
        if (width_px, height_px) == (k.width_px, k.height_px):
            return self.head()
        if abs(width_px * k.height_px - height_px * k.width_px) > 0:
            raise ValueError(
                f"camera frames are {width_px}x{height_px} but the sensor head was calibrated at "
                f"{k.width_px}x{k.height_px} (another aspect ratio); recalibrate at this "
                "resolution with `mas calibrate intrinsics`"
            )
        return SensorHead(k.scaled(width_px, height_px), self.extrinsics, self.laser)


def _is_rotation(r: np.ndarray) -> bool:
    return bool(
        np.allclose(r @ r.T, np.eye(3), atol=ROTATION_TOLERANCE)
        and abs(float(np.linalg.det(r)) - 1.0) < ROTATION_TOLERANCE
    )
