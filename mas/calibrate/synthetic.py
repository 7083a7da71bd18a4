"""Calibration scenes with known truth, for tests and benchmarks: targets on the floor seen
through a camera model, a robot pitching on flat floor (laser line and inclinometer, recorded
as the MAS records them), and an inclinometer in known poses.

Images are rendered through the same camera model (with distortion) as
mas.perception.synthetic's checkerboards: rays through sub-pixel samples meet the target plane
and are shaded from the target's texture.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from common.recorder import Recorder
from mas.calibrate.extrinsics import Placement
from mas.calibrate.level import min_rotation
from mas.calibrate.targets import TargetSpec
from mas.calibrate.time_offset import IMU_CHANNEL, LINE_CHANNEL
from mas.inclinometer.attitude import DeviceAttitude
from mas.inclinometer.mount import Mount, MountConfig
from mas.perception.geometry import CV_TO_C, Extrinsics, SensorHead
from mas.perception.synthetic import CheckerboardRenderer, LineStyle, floor_line_rows, render_line
from vehicle.frames import FloatArray, roll_pitch_from_rotation, rotation


def target_texture(spec: TargetSpec, px_per_square: int = 40) -> NDArray[np.uint8]:
    """The printed face of the target over exactly its square grid (row 0 at y_T = -h/2)."""
    w, h = spec.size_m
    cols, rows = round(w / spec.square_m), round(h / spec.square_m)
    if spec.kind == "charuco":
        img = spec.charuco_board().generateImage(
            (cols * px_per_square, rows * px_per_square), marginSize=0, borderBits=1
        )
        out: NDArray[np.uint8] = np.asarray(img, dtype=np.uint8)
        return out
    i = np.arange(cols * px_per_square) // px_per_square
    j = np.arange(rows * px_per_square) // px_per_square
    dark = (i[None, :] + j[:, None]) % 2 == 0
    return np.where(dark, 0, 255).astype(np.uint8)


class FloorTargetRenderer(CheckerboardRenderer):
    """Renders a target lying on the floor at a :class:`Placement`, seen from a camera pose."""

    def render_target(
        self,
        spec: TargetSpec,
        placement: Placement,
        extrinsics: Extrinsics,
        rng: np.random.Generator,
        *,
        noise_std: float = 2.0,
        floor_level: float = 110.0,
        border_m: float = 0.02,
        mirror: bool = False,
    ) -> NDArray[np.uint8]:
        tex = target_texture(spec)
        w, h = spec.size_m
        # {T} -> OpenCV camera: p_cv = CV_TO_C^T (R_BC^T (R_BT p_T + c - t_BC))
        r_cb = extrinsics.r().T
        r_cv = CV_TO_C.T @ r_cb @ placement.r_bt()
        t_cv = CV_TO_C.T @ r_cb @ (np.asarray(placement.center_b_m) - extrinsics.t())
        n = r_cv[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            depth = float(n @ t_cv) / (self.rays @ n)
        local = (self.rays * depth[..., None] - t_cv) @ r_cv  # {T} coordinates
        u, v = local[..., 0] + w / 2, local[..., 1] + h / 2
        inside = (u >= 0) & (u < w) & (v >= 0) & (v < h) & (depth > 0)
        on_board = (
            (u >= -border_m) & (u < w + border_m) & (v >= -border_m) & (v < h + border_m)
        ) & (depth > 0)
        ty = np.clip((v / h * tex.shape[0]).astype(int), 0, tex.shape[0] - 1)
        tx = np.clip((u / w * tex.shape[1]).astype(int), 0, tex.shape[1] - 1)
        shade = np.where(inside, 25.0 + tex[ty, tx] * (200.0 / 255.0), 225.0)
        shade = np.where(on_board, shade, floor_level)
        k, s = self.intrinsics, self.s
        img: FloatArray = shade.reshape(k.height_px, s, k.width_px, s).mean(axis=(1, 3))
        if noise_std > 0:
            img = img + rng.normal(0.0, noise_std, img.shape)
        out: NDArray[np.uint8] = np.clip(np.rint(img), 0, 255).astype(np.uint8)
        return np.ascontiguousarray(out[:, ::-1]) if mirror else out


def head_on_floor(head: SensorHead, roll_rad: float, pitch_rad: float) -> SensorHead:
    """The head of a body at (roll, pitch) relative to the floor, rotated about its origin on
    the floor, expressed in the floor's frame (so ``floor_line_rows`` draws its line)."""
    r_fb = rotation(roll_rad, pitch_rad)
    r = r_fb @ head.extrinsics.r()
    t = r_fb @ head.extrinsics.t()
    rows = tuple(tuple(float(x) for x in row) for row in r)
    ext = Extrinsics((rows[0], rows[1], rows[2]), (float(t[0]), float(t[1]), float(t[2])))  # type: ignore[arg-type]
    return SensorHead(head.intrinsics, ext, head.laser)


def pitch_motion(seed: int, amplitude_deg: float = 0.5) -> Callable[[FloatArray], FloatArray]:
    """An irregular body pitch theta(t) in radians: six sines between 0.5 and 3 Hz (a robot
    rocked on its tracks)."""
    rng = np.random.default_rng(seed)
    freqs = rng.uniform(0.5, 3.0, 6)
    phases = rng.uniform(0.0, 2 * math.pi, 6)
    amps = rng.uniform(0.4, 1.2, 6) * amplitude_deg / 2

    def theta(t: FloatArray) -> FloatArray:
        t = np.atleast_1d(np.asarray(t, dtype=np.float64))
        wave = amps[:, None] * np.sin(2 * math.pi * freqs[:, None] * t[None, :] + phases[:, None])
        out: FloatArray = np.radians(wave.sum(axis=0))
        return out

    return theta


@dataclass(frozen=True)
class DriveTruth:
    imu_delay_s: float
    frames: int
    imu_samples: int


def write_pitching_drive(
    path: Path,
    head: SensorHead,
    *,
    imu_delay_s: float,
    duration_s: float = 30.0,
    frame_period_s: float = 0.1,
    imu_period_s: float = 0.01,
    seed: int = 0,
    row_noise_px: float = 0.1,
    imu_noise_deg: float = 0.02,
    floor_slope_deg: float = 1.0,
    t0_s: float = 1000.0,
) -> DriveTruth:
    """An MCAP recording of a robot pitching on a flat floor, as the MAS records it:
    ``mas/line`` {t_s, rows} per frame and ``mas/imu`` {t_s, roll_rad, pitch_rad}, with the
    inclinometer's time stamps ``imu_delay_s`` late (a reading stamped s shows the body at
    s - imu_delay_s). The floor slopes (the inclinometer sees that, the line does not)."""
    rng = np.random.default_rng(seed)
    theta = pitch_motion(seed)
    t_frames = t0_s + np.arange(0.0, duration_s, frame_period_s)
    t_frames = t_frames + rng.uniform(0.0, 0.2 * frame_period_s, t_frames.size)
    t_imu = t0_s + np.arange(0.0, duration_s, imu_period_s)
    slope = math.radians(floor_slope_deg)
    with Recorder(path, fsync_interval_s=None) as rec:
        events: list[tuple[float, str, dict[str, object]]] = []
        for t, th in zip(t_frames, theta(t_frames - t0_s), strict=True):
            rows = floor_line_rows(head_on_floor(head, 0.0, float(th)))
            rows = rows + rng.normal(0.0, row_noise_px, rows.shape)
            events.append((float(t), LINE_CHANNEL, {"t_s": float(t), "rows": rows.tolist()}))
        true = theta(t_imu - imu_delay_s - t0_s) + slope
        noisy = true + np.radians(rng.normal(0.0, imu_noise_deg, t_imu.size))
        for t, p in zip(t_imu, noisy, strict=True):
            events.append(
                (float(t), IMU_CHANNEL, {"t_s": float(t), "roll_rad": 0.0, "pitch_rad": float(p)})
            )
        events.sort(key=lambda e: e[0])
        for t, channel, msg in events:
            rec.write(channel, int(t * 1e9), msg)
        rec.flush()
    return DriveTruth(imu_delay_s, int(t_frames.size), int(t_imu.size))


def floor_frame(
    head: SensorHead,
    rng: np.random.Generator,
    *,
    roll_rad: float = 0.0,
    pitch_rad: float = 0.0,
    floor_z_m: float = 0.0,
    style: LineStyle | None = None,
    obstacle: tuple[float, float, float] | None = None,
) -> NDArray[np.uint8]:
    """A laser-line frame of flat floor for a body at (roll, pitch) relative to the floor.

    ``obstacle`` = (y_min_m, y_max_m, height_m): a box across part of the line (in {B} y),
    drawn where the sheet meets its top instead of the floor."""
    on_floor = head_on_floor(head, roll_rad, pitch_rad)
    rows = floor_line_rows(on_floor, floor_z_m)
    if obstacle is not None:
        y0, y1, hgt = obstacle
        top = floor_line_rows(on_floor, floor_z_m + hgt)
        cols = np.arange(rows.size, dtype=np.float64)
        pts = head.triangulate(cols, top)
        over = (pts[:, 1] >= y0) & (pts[:, 1] <= y1)
        rows = np.where(over, top, rows)
    return render_line(rows, head.intrinsics.height_px, style or LineStyle(), rng)


def floor_pose(
    slope_x_deg: float = 1.2, slope_y_deg: float = -0.8, heading_deg: float = 30.0
) -> FloatArray:
    """R_WB of a robot resting on a plane with these gradients (deg along world x, y)."""
    n = np.array([math.tan(math.radians(slope_x_deg)), math.tan(math.radians(slope_y_deg)), 1.0])
    n /= np.linalg.norm(n)
    out: FloatArray = min_rotation(np.array([0.0, 0.0, 1.0]), n) @ rotation(
        0.0, 0.0, math.radians(heading_deg)
    )
    return out


def calibration_poses(base: FloatArray | None = None) -> dict[str, FloatArray]:
    """The poses `mas calibrate level` asks for: level, nose-up (front on a 5 cm board),
    left-up, and turned 180 deg about the floor's normal on the same spot."""
    r = floor_pose() if base is None else base
    return {
        "level": r,
        "nose-up": r @ rotation(0.0, math.radians(-4.1), 0.0),
        "left-up": r @ rotation(math.radians(5.9), 0.0, 0.0),
        "turned": r @ rotation(0.0, 0.0, math.pi),
    }


def euler(r_wb: FloatArray) -> tuple[float, float, float]:
    """(roll, pitch, yaw) with rotation(roll, pitch, yaw) == r_wb."""
    roll, pitch = roll_pitch_from_rotation(r_wb)
    return roll, pitch, math.atan2(float(r_wb[1, 0]), float(r_wb[0, 0]))


def device_reading(mount: MountConfig, r_wb: FloatArray) -> DeviceAttitude:
    """What a device on ``mount`` (with its offsets as a bias) reports for a body at r_wb,
    exactly as the emulator encodes it."""
    return Mount(mount).to_device(*euler(r_wb))
