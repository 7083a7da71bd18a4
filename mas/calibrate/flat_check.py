"""Verification on flat ground (pure): does the calibrated sensor head see the floor the robot
stands on?

With the robot on a flat floor, every laser point lies on the plane the tracks rest on, which is
z_b = 0 in {B} whatever the floor's slope. So:

- the height residual of the points (their z_b) shows the camera pose and laser plane errors
  directly;
- the roll the terrain model will predict at D_tr (eq 9: the line's height under the left and
  right tracks, y_b = +-W/2) must equal the current roll, and the pitch (eq 13: the line's height
  on the centre line against the ground under the rear of the tracks, one track length L_fr
  behind) the current pitch. On a level floor both are zero, which the inclinometer must read
  too.

A small object across the LEFT part of the line (``left_object``) checks handedness: its points
stand above the floor and must lie at y_b > 0. A mirrored image or a sign error anywhere puts
them on the right, which would turn every roll prediction around.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from vehicle.frames import FloatArray

OBJECT_MIN_HEIGHT_M = 0.02  # points this high above the floor belong to the test object
MIN_POINTS = 20


@dataclass(frozen=True)
class Thresholds:
    max_angle_deg: float = 1.0  # predicted roll/pitch at D_tr vs the inclinometer
    max_height_mm: float = 10.0  # RMS and |mean| of the points' height over the floor
    max_level_deg: float = 0.5  # inclinometer on a floor said to be level


@dataclass(frozen=True)
class FrameCheck:
    points: int
    height_mean_m: float
    height_rms_m: float
    height_max_m: float
    roll_change_rad: float  # predicted roll at D_tr minus current roll (eq 9 on this line)
    pitch_change_rad: float  # predicted pitch at D_tr minus current pitch (eq 13)
    span_m: tuple[float, float]  # the line's extent in y_b
    object_y_m: float | None  # mean y_b of the raised points (left-object test)
    object_points: int


def check_frame(
    points_b: FloatArray,
    track_width_m: float,
    track_length_m: float,
    *,
    left_object: bool = False,
) -> FrameCheck:
    """The flat-floor figures of one frame's laser points in {B} (NaN rows allowed). With
    ``left_object`` the points over 2 cm high are the test object, not floor."""
    pts = np.asarray(points_b, dtype=np.float64).reshape(-1, 3)
    pts = pts[np.isfinite(pts).all(axis=1)]
    raised = (pts[:, 2] > OBJECT_MIN_HEIGHT_M) if left_object else np.zeros(len(pts), bool)
    obj, floor = pts[raised], pts[~raised]
    if floor.shape[0] < MIN_POINTS:
        raise ValueError(
            f"only {floor.shape[0]} laser points on the floor (need {MIN_POINTS}): check that "
            "the laser is on and the line is found (`mas laser-line IMAGE --overlay OUT.png`)"
        )
    z = floor[:, 2]
    y = floor[:, 1]
    design = np.column_stack([np.ones_like(y), y])
    (z0, slope), *_ = np.linalg.lstsq(design, z, rcond=None)
    half = track_width_m / 2
    z_left, z_right = z0 + slope * half, z0 - slope * half
    return FrameCheck(
        points=int(floor.shape[0]),
        height_mean_m=float(np.mean(z)),
        height_rms_m=float(np.sqrt(np.mean(z**2))),
        height_max_m=float(np.max(np.abs(z))),
        roll_change_rad=math.atan2(z_left - z_right, track_width_m),
        pitch_change_rad=-math.atan2(z0, track_length_m),
        span_m=(float(np.min(y)), float(np.max(y))),
        object_y_m=float(np.mean(obj[:, 1])) if obj.shape[0] else None,
        object_points=int(obj.shape[0]),
    )


@dataclass(frozen=True)
class Verdict:
    name: str
    ok: bool
    value: str
    limit: str
    fix: str = ""


@dataclass(frozen=True)
class CheckReport:
    frames: int
    roll_rad: float  # the inclinometer (current attitude)
    pitch_rad: float
    predicted_roll_rad: float  # at D_tr
    predicted_pitch_rad: float
    height_mean_mm: float
    height_rms_mm: float
    height_max_mm: float
    span_m: tuple[float, float]
    verdicts: tuple[Verdict, ...]

    @property
    def ok(self) -> bool:
        return all(v.ok for v in self.verdicts)


def evaluate(
    frames: Sequence[FrameCheck],
    roll_rad: float,
    pitch_rad: float,
    track_width_m: float,
    thresholds: Thresholds = Thresholds(),
    *,
    level_floor: bool = False,
    left_object: bool = False,
) -> CheckReport:
    """Pass/fail verdicts over the frames (medians of the per-frame figures)."""
    if not frames:
        raise ValueError("no frames to check")
    med = float(np.median([f.height_mean_m for f in frames]))
    rms = float(np.sqrt(np.mean([f.height_rms_m**2 for f in frames])))
    worst = float(np.max([f.height_max_m for f in frames]))
    d_roll = float(np.median([f.roll_change_rad for f in frames]))
    d_pitch = float(np.median([f.pitch_change_rad for f in frames]))
    span = (
        float(np.median([f.span_m[0] for f in frames])),
        float(np.median([f.span_m[1] for f in frames])),
    )
    t = thresholds
    geometry_fix = (
        "re-run `mas calibrate extrinsics` (camera pose), then `mas calibrate laser-plane`"
    )
    verdicts = [
        Verdict(
            "height_mean",
            abs(med) * 1e3 <= t.max_height_mm,
            f"{med * 1e3:+.1f} mm",
            f"|mean| <= {t.max_height_mm:g} mm",
            geometry_fix,
        ),
        Verdict(
            "height_rms",
            rms * 1e3 <= t.max_height_mm,
            f"{rms * 1e3:.1f} mm",
            f"<= {t.max_height_mm:g} mm",
            "the line is not straight on the floor: check the floor is flat and clear, then "
            + geometry_fix,
        ),
        Verdict(
            "predicted_roll",
            abs(math.degrees(d_roll)) <= t.max_angle_deg,
            f"{math.degrees(roll_rad + d_roll):+.2f} deg (inclinometer {math.degrees(roll_rad):+.2f})",
            f"within {t.max_angle_deg:g} deg of the inclinometer",
            "the camera's roll is off: " + geometry_fix,
        ),
        Verdict(
            "predicted_pitch",
            abs(math.degrees(d_pitch)) <= t.max_angle_deg,
            f"{math.degrees(pitch_rad + d_pitch):+.2f} deg (inclinometer {math.degrees(pitch_rad):+.2f})",
            f"within {t.max_angle_deg:g} deg of the inclinometer",
            "the camera's pitch or height is off: " + geometry_fix,
        ),
        Verdict(
            "line_covers_tracks",
            span[0] <= -track_width_m / 2 and span[1] >= track_width_m / 2,
            f"y from {span[0]:+.2f} to {span[1]:+.2f} m",
            f"beyond +-{track_width_m / 2:.2f} m (both tracks)",
            "widen the laser fan or centre it; the roll prediction needs both tracks",
        ),
    ]
    if level_floor:
        tilt = math.degrees(math.hypot(roll_rad, pitch_rad))
        verdicts.append(
            Verdict(
                "inclinometer_level",
                tilt <= t.max_level_deg,
                f"roll {math.degrees(roll_rad):+.2f}, pitch {math.degrees(pitch_rad):+.2f} deg",
                f"within {t.max_level_deg:g} deg on a level floor",
                "re-run `mas calibrate level`",
            )
        )
    if left_object:
        ys = [f.object_y_m for f in frames if f.object_y_m is not None]
        n = int(np.median([f.object_points for f in frames]))
        if not ys or n < 5:
            verdicts.append(
                Verdict(
                    "handedness",
                    False,
                    "no raised points",
                    "an object >= 2 cm high on the left of the line",
                    "put a box (>= 2 cm high) across the LEFT part of the laser line",
                )
            )
        else:
            y_obj = float(np.median(ys))
            verdicts.append(
                Verdict(
                    "handedness",
                    y_obj > 0,
                    f"object seen at y {y_obj:+.2f} m ({'left' if y_obj > 0 else 'RIGHT'})",
                    "y > 0 (left)",
                    "left and right are swapped: the image is mirrored (camera flip setting) "
                    "or the camera pose is rotated 180 deg; fix the camera, then recalibrate",
                )
            )
    return CheckReport(
        frames=len(frames),
        roll_rad=roll_rad,
        pitch_rad=pitch_rad,
        predicted_roll_rad=roll_rad + d_roll,
        predicted_pitch_rad=pitch_rad + d_pitch,
        height_mean_mm=med * 1e3,
        height_rms_mm=rms * 1e3,
        height_max_mm=worst * 1e3,
        span_m=span,
        verdicts=tuple(verdicts),
    )
