"""Camera intrinsics from checkerboard images (OpenCV: findChessboardCorners, cornerSubPix,
calibrateCamera) with per-image reprojection errors and rejection of bad views."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from mas.perception.calibration import CalibrationError
from mas.perception.geometry import CameraIntrinsics

OUTLIER_FACTOR = 3.0  # a view whose error exceeds 3x the median (and OUTLIER_MIN_PX) is dropped
OUTLIER_MIN_PX = 0.5


@dataclass(frozen=True)
class ViewResult:
    name: str
    found: bool
    error_px: float | None  # RMS reprojection error of this view, None if not used
    note: str = ""


@dataclass(frozen=True)
class IntrinsicsResult:
    intrinsics: CameraIntrinsics
    rms_px: float
    views: list[ViewResult]

    @property
    def used(self) -> int:
        return sum(1 for v in self.views if v.error_px is not None)


def board_points(pattern: tuple[int, int], square_m: float) -> NDArray[np.float32]:
    cols, rows = pattern
    grid = np.mgrid[0:cols, 0:rows].T.reshape(-1, 2)
    pts = np.zeros((cols * rows, 3), np.float32)
    pts[:, :2] = grid * square_m
    return pts


def find_corners(grey: NDArray[np.uint8], pattern: tuple[int, int]) -> NDArray[np.float32] | None:
    """Sub-pixel inner corners, or None when the whole board is not visible."""
    flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
    ok, corners = cv2.findChessboardCorners(grey, pattern, flags=flags)
    if not ok or corners is None:
        return None
    # the refinement window must stay inside one square: a third of the corner spacing
    c = corners.reshape(-1, 2)
    spacing = float(np.median(np.linalg.norm(np.diff(c[: pattern[0]], axis=0), axis=1)))
    half = int(max(2, min(11, spacing / 3)))
    criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 100, 1e-4)
    refined = cv2.cornerSubPix(grey, corners, (half, half), (-1, -1), criteria)
    out: NDArray[np.float32] = refined.reshape(-1, 1, 2).astype(np.float32)
    return out


def calibrate(
    images: list[tuple[str, NDArray[np.uint8]]],
    pattern: tuple[int, int],
    square_m: float,
    *,
    min_images: int = 8,
    fix_k3: bool = True,
) -> IntrinsicsResult:
    """Intrinsics from the images in which the whole board was found.

    Raises CalibrationError when fewer than ``min_images`` views are usable.
    """
    h, w = images[0][1].shape
    obj = board_points(pattern, square_m)
    found: list[tuple[str, NDArray[np.float32]]] = []
    views: dict[str, ViewResult] = {}
    for name, grey in images:
        corners = find_corners(grey, pattern)
        if corners is None:
            views[name] = ViewResult(name, False, None, f"no {pattern[0]}x{pattern[1]} board found")
        else:
            found.append((name, corners))
    _need(found, min_images, pattern, len(images))
    flags = cv2.CALIB_FIX_K3 if fix_k3 else 0
    rms, k, dist, errors = _run(found, obj, (w, h), flags)
    median = float(np.median(errors))
    bad = [i for i, e in enumerate(errors) if e > OUTLIER_FACTOR * median and e > OUTLIER_MIN_PX]
    if bad and len(found) - len(bad) >= min_images:
        for i in bad:
            name = found[i][0]
            views[name] = ViewResult(
                name,
                True,
                None,
                f"dropped: {errors[i]:.2f} px error, over {OUTLIER_FACTOR:g}x the median",
            )
        found = [f for i, f in enumerate(found) if i not in bad]
        rms, k, dist, errors = _run(found, obj, (w, h), flags)
    for (name, _), e in zip(found, errors, strict=True):
        views[name] = ViewResult(name, True, float(e))
    d = [float(x) for x in np.asarray(dist).ravel()[:5]] + [0.0] * 5
    intr = CameraIntrinsics(
        width_px=w,
        height_px=h,
        fx_px=float(k[0, 0]),
        fy_px=float(k[1, 1]),
        cx_px=float(k[0, 2]),
        cy_px=float(k[1, 2]),
        distortion=(d[0], d[1], d[2], d[3], d[4]),
    )
    return IntrinsicsResult(intr, float(rms), [views[name] for name, _ in images])


def _need(
    found: list[tuple[str, NDArray[np.float32]]],
    min_images: int,
    pattern: tuple[int, int],
    total: int,
) -> None:
    if len(found) < min_images:
        raise CalibrationError(
            f"the {pattern[0]}x{pattern[1]} board was found in {len(found)} of {total} images; "
            f"at least {min_images} are needed. Fix: check --board (inner corners, COLSxROWS), "
            "keep the whole board in view and sharp, and take views at several tilts"
        )


def _run(
    found: list[tuple[str, NDArray[np.float32]]],
    obj: NDArray[np.float32],
    size: tuple[int, int],
    flags: int,
) -> tuple[float, NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    objs = [obj] * len(found)
    imgs = [c for _, c in found]
    rms, k, dist, _rv, _tv, _si, _se, per_view = cv2.calibrateCameraExtended(
        objs, imgs, size, np.zeros((3, 3)), np.zeros(5), flags=flags
    )
    return (
        float(rms),
        np.asarray(k, np.float64),
        np.asarray(dist, np.float64),
        np.asarray(per_view, np.float64).ravel(),
    )
