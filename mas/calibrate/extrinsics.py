"""The camera's pose in {B} from a target lying on the floor at a measured place (cv2.solvePnP).

The target's frame {T} sits at a measured position in {B}: its centre at ``center_b_m`` and
its x axis at ``yaw`` counter-clockwise from X_b (seen from above), face up, so z_T = -Z_b.
solvePnP gives the target in the camera's frame; composing the two gives the camera in {B}
(p_B = R p_C + t, the paper's eq 6 in general form).

Checks that turn user mistakes into errors instead of a wrong calibration:

- of a checkerboard's two labellings (it looks the same turned by 180 degrees), the one whose
  camera is nearer the robot's origin is the real one (the other puts the camera beyond the
  board);
- the camera must be above the floor (below means the target lies face down or the image is
  mirrored), its optical axis must point forward within 45 degrees (otherwise the target's axes
  are swapped or its yaw is wrong), and it must sit on the robot (within 2 m of the origin).

The residuals: reprojection error in pixels, and the floor error in millimetres (every corner
seen through the result, intersected with the floor, against where it really is).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from mas.calibrate.targets import Detection, FloatArray
from mas.perception.calibration import CalibrationError
from mas.perception.geometry import CV_TO_C, CameraIntrinsics, Extrinsics, LaserPlane, SensorHead
from vehicle.frames import roll_pitch_from_rotation

MAX_HEADING_DEG = 45.0
MAX_REACH_M = 2.0
MIN_HEIGHT_M = 0.05


@dataclass(frozen=True)
class Placement:
    """Where the target lies, measured with a tape: its grid centre in {B} and heading."""

    center_b_m: tuple[float, float, float]
    yaw_rad: float

    def r_bt(self) -> FloatArray:
        """{T}'s axes in {B}: x at the yaw in the floor plane, z down into the floor."""
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        x = np.array([c, s, 0.0])
        z = np.array([0.0, 0.0, -1.0])
        return np.column_stack([x, np.cross(z, x), z])

    def to_body(self, points_t: FloatArray) -> FloatArray:
        out: FloatArray = points_t @ self.r_bt().T + np.asarray(self.center_b_m)
        return out


@dataclass(frozen=True)
class ViewFit:
    name: str
    corners: int
    labelling: int  # which of the detection's labellings was used
    rms_px: float


@dataclass(frozen=True)
class ExtrinsicsResult:
    extrinsics: Extrinsics
    views: tuple[ViewFit, ...]
    rms_px: float
    max_px: float
    floor_rms_mm: float
    floor_max_mm: float
    camera_roll_deg: float  # R = Rz(yaw) Ry(pitch) Rx(roll); pitch is eq 6's theta_bc
    camera_pitch_deg: float
    camera_yaw_deg: float
    problems: tuple[str, ...]  # implausible pose: refused unless the user insists


def _k_dist(k: CameraIntrinsics) -> tuple[FloatArray, FloatArray]:
    return k.matrix(), np.asarray(k.distortion, dtype=np.float64)


def _solve(
    k: CameraIntrinsics,
    obj_b: FloatArray,
    img: FloatArray,
    guess: tuple[FloatArray, FloatArray] | None = None,
) -> tuple[FloatArray, FloatArray]:
    """rvec, tvec mapping {B} points into OpenCV's camera frame."""
    kmat, dist = _k_dist(k)
    obj = np.ascontiguousarray(obj_b, dtype=np.float64).reshape(-1, 1, 3)
    pts = np.ascontiguousarray(img, dtype=np.float64).reshape(-1, 1, 2)
    if guess is None:
        ok, rvec, tvec = cv2.solvePnP(obj, pts, kmat, dist, flags=cv2.SOLVEPNP_IPPE)
    else:
        ok, rvec, tvec = cv2.solvePnP(
            obj,
            pts,
            kmat,
            dist,
            rvec=guess[0].copy(),
            tvec=guess[1].copy(),
            useExtrinsicGuess=True,
            flags=cv2.SOLVEPNP_ITERATIVE,
        )
    if not ok:
        raise CalibrationError("solvePnP found no pose; check the intrinsics and the images")
    rvec, tvec = cv2.solvePnPRefineLM(obj, pts, kmat, dist, rvec, tvec)
    return np.asarray(rvec, np.float64), np.asarray(tvec, np.float64)


def _reprojection(
    k: CameraIntrinsics, obj_b: FloatArray, img: FloatArray, rvec: FloatArray, tvec: FloatArray
) -> FloatArray:
    kmat, dist = _k_dist(k)
    proj, _ = cv2.projectPoints(obj_b.reshape(-1, 1, 3), rvec, tvec, kmat, dist)
    out: FloatArray = np.linalg.norm(proj.reshape(-1, 2) - img, axis=1)
    return out


def camera_extrinsics(rvec: FloatArray, tvec: FloatArray) -> Extrinsics:
    """The camera pose in {B} from solvePnP's {B} -> OpenCV-camera transform."""
    r_cv_b, _ = cv2.Rodrigues(rvec)
    r_bc = r_cv_b.T @ CV_TO_C.T  # p_C = CV_TO_C p_cv
    t_bc = -r_cv_b.T @ tvec.ravel()
    u, _s, vt = np.linalg.svd(r_bc)  # re-orthonormalise against rounding
    r = u @ vt
    rows = tuple(tuple(float(v) for v in row) for row in r)
    return Extrinsics(
        (rows[0], rows[1], rows[2]),  # type: ignore[arg-type]
        (float(t_bc[0]), float(t_bc[1]), float(t_bc[2])),
    )


def camera_angles_deg(ext: Extrinsics) -> tuple[float, float, float]:
    """(roll, pitch, yaw) of the camera in {B}: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r = ext.r()
    roll, pitch = roll_pitch_from_rotation(r)
    yaw = math.atan2(float(r[1, 0]), float(r[0, 0]))
    return math.degrees(roll), math.degrees(pitch), math.degrees(yaw)


def plausibility_problems(ext: Extrinsics, floor_z_m: float) -> list[str]:
    """Why this camera pose cannot be the robot's camera (empty when it is plausible)."""
    problems = []
    t = ext.t()
    axis = ext.r()[:, 0]  # the optical axis X_c in {B}
    if t[2] < floor_z_m + MIN_HEIGHT_M:
        problems.append(
            f"the camera comes out {t[2] - floor_z_m:+.2f} m from the floor (below it or on "
            "it): the target lies face down or the image is mirrored (check the camera's flip "
            "settings, e.g. `v4l2-ctl --list-ctrls | grep flip`)"
        )
    if math.hypot(axis[0], axis[1]) > 0.3:  # not looking straight down
        heading = math.degrees(math.atan2(axis[1], axis[0]))
        if abs(heading) > MAX_HEADING_DEG:
            side = "left" if heading > 0 else "right"
            where = "backwards" if abs(heading) > 135 else f"to the {side}"
            problems.append(
                f"the optical axis points {where} (heading {heading:+.0f} deg): the target's "
                "axes are swapped or its yaw is wrong (--target-yaw-deg; for a checkerboard "
                "also the order of --board COLSxROWS)"
            )
    if math.hypot(t[0], t[1]) > MAX_REACH_M or t[2] > MAX_REACH_M + floor_z_m:
        problems.append(
            f"the camera comes out at ({t[0]:+.2f}, {t[1]:+.2f}, {t[2]:+.2f}) m, not on the "
            "robot: check --target-center-m (metres, in {B}: X forward, Y left)"
        )
    return problems


def calibrate_extrinsics(
    intrinsics: CameraIntrinsics, detections: Sequence[Detection], placement: Placement
) -> ExtrinsicsResult:
    """The camera pose from images of one target placement (several frames average)."""
    if not detections:
        raise CalibrationError("no image shows the target")
    chosen: list[tuple[Detection, int, FloatArray]] = []
    guess: tuple[FloatArray, FloatArray] | None = None
    for det in detections:
        options = []
        for i, obj_t in enumerate(det.labellings):
            obj_b = placement.to_body(obj_t)
            rvec, tvec = _solve(intrinsics, obj_b, det.image_points)
            ext = camera_extrinsics(rvec, tvec)
            options.append((math.hypot(*ext.t()[:2]), i, obj_b, (rvec, tvec)))
        options.sort(key=lambda o: o[0])
        _, index, obj_b, pose = options[0]
        chosen.append((det, index, obj_b))
        guess = guess or pose
    assert guess is not None
    obj_all = np.concatenate([c[2] for c in chosen])
    img_all = np.concatenate([c[0].image_points for c in chosen])
    rvec, tvec = _solve(intrinsics, obj_all, img_all, guess)
    ext = camera_extrinsics(rvec, tvec)
    errors = _reprojection(intrinsics, obj_all, img_all, rvec, tvec)
    views = []
    at = 0
    for det, index, _obj in chosen:
        n = det.image_points.shape[0]
        e = errors[at : at + n]
        at += n
        views.append(ViewFit(det.name, n, index, float(np.sqrt(np.mean(e**2)))))
    floor = floor_errors_m(intrinsics, ext, img_all, obj_all)
    roll, pitch, yaw = camera_angles_deg(ext)
    return ExtrinsicsResult(
        extrinsics=ext,
        views=tuple(views),
        rms_px=float(np.sqrt(np.mean(errors**2))),
        max_px=float(np.max(errors)),
        floor_rms_mm=float(np.sqrt(np.mean(floor**2)) * 1e3),
        floor_max_mm=float(np.max(floor) * 1e3),
        camera_roll_deg=roll,
        camera_pitch_deg=pitch,
        camera_yaw_deg=yaw,
        problems=tuple(plausibility_problems(ext, placement.center_b_m[2])),
    )


def floor_errors_m(
    intrinsics: CameraIntrinsics, ext: Extrinsics, image_points: FloatArray, true_b: FloatArray
) -> FloatArray:
    """Distance between each corner's ray meeting its plane (z_b of the truth) and the truth."""
    head = SensorHead(intrinsics, ext, LaserPlane())
    d_b = head.rays_c(image_points[:, 0], image_points[:, 1]) @ ext.r().T
    t = ext.t()
    with np.errstate(divide="ignore", invalid="ignore"):
        s = (true_b[:, 2] - t[2]) / d_b[:, 2]
    hit = t + d_b * s[:, None]
    out: FloatArray = np.linalg.norm(hit - true_b, axis=1)
    return np.where(np.isfinite(out), out, np.inf)
