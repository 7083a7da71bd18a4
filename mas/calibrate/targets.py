"""Calibration targets lying on the floor: a checkerboard or a ChArUco board, and their
detection in an image (OpenCV).

Every target has one frame {T}: the origin at the centre of its square grid, x along the
grid's first dimension (COLS), y along the second, z = x cross y pointing INTO the board (away
from a camera that sees its printed face). For a ChArUco board that is OpenCV's board frame
(x to the right and y down the printed sheet) moved to the centre.

A checkerboard looks the same turned by 180 degrees, so its corners come with two labellings;
:func:`detect` returns both and the extrinsics solver picks the one that puts the camera on
the robot. A ChArUco board's markers label every corner uniquely (and a mirrored image does
not decode), so it has one.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import cv2
import numpy as np
from numpy.typing import NDArray

from mas.calibrate.intrinsics import find_corners

FloatArray = NDArray[np.float64]
TargetKind = Literal["checkerboard", "charuco"]

DICTIONARIES = {
    "4X4_50": cv2.aruco.DICT_4X4_50,
    "4X4_100": cv2.aruco.DICT_4X4_100,
    "5X5_50": cv2.aruco.DICT_5X5_50,
    "5X5_100": cv2.aruco.DICT_5X5_100,
    "6X6_50": cv2.aruco.DICT_6X6_50,
    "6X6_250": cv2.aruco.DICT_6X6_250,
}
MIN_CHARUCO_CORNERS = 8


@dataclass(frozen=True)
class TargetSpec:
    kind: TargetKind
    grid: tuple[int, int]  # checkerboard: inner corners; charuco: squares (COLS, ROWS)
    square_m: float
    marker_m: float = 0.0  # charuco only
    dictionary: str = "4X4_50"

    def charuco_board(self) -> cv2.aruco.CharucoBoard:
        d = cv2.aruco.getPredefinedDictionary(DICTIONARIES[self.dictionary])
        return cv2.aruco.CharucoBoard(self.grid, self.square_m, self.marker_m, d)

    @property
    def size_m(self) -> tuple[float, float]:
        """The square grid's extent along x and y (a checkerboard has one more square than
        inner corners)."""
        cols, rows = self.grid
        if self.kind == "checkerboard":
            cols, rows = cols + 1, rows + 1
        return cols * self.square_m, rows * self.square_m


@dataclass(frozen=True)
class Detection:
    name: str
    image_points: FloatArray  # (N, 2) pixels
    labellings: tuple[FloatArray, ...]  # candidate (N, 3) positions in {T}, one per labelling


class TargetNotFoundError(ValueError):
    """The target is not (fully) visible in an image; the message says why."""


def _checkerboard_points(spec: TargetSpec) -> FloatArray:
    cols, rows = spec.grid
    i, j = np.meshgrid(np.arange(cols), np.arange(rows))
    pts = np.zeros((cols * rows, 3))
    pts[:, 0] = (i.ravel() - (cols - 1) / 2) * spec.square_m
    pts[:, 1] = (j.ravel() - (rows - 1) / 2) * spec.square_m
    return pts


def _cross2(a: FloatArray, b: FloatArray) -> float:
    return float(a[0] * b[1] - a[1] * b[0])


def detect(spec: TargetSpec, name: str, grey: NDArray[np.uint8]) -> Detection:
    """The target's corners in one image, with their candidate positions in {T}."""
    if spec.kind == "checkerboard":
        return _detect_checkerboard(spec, name, grey)
    return _detect_charuco(spec, name, grey)


def _detect_checkerboard(spec: TargetSpec, name: str, grey: NDArray[np.uint8]) -> Detection:
    cols, rows = spec.grid
    found = find_corners(grey, (cols, rows))
    if found is None:
        raise TargetNotFoundError(
            f"{name}: no {cols}x{rows} checkerboard (inner corners) found; keep the whole board "
            "in view, sharp and evenly lit, and check --board"
        )
    c = found.reshape(rows, cols, 2).astype(np.float64)
    # {T} is right-handed with z into the board: seen from the camera (image x right, y down)
    # its x and y axes turn the same way as the image's; reverse each row if they do not
    if _cross2(c[0, -1] - c[0, 0], c[-1, 0] - c[0, 0]) < 0:
        c = c[:, ::-1]
    pts = c.reshape(-1, 2)
    obj = _checkerboard_points(spec)
    turned = obj * np.array([-1.0, -1.0, 1.0])  # the same corners labelled from the far end
    return Detection(name, pts, (obj, turned))


def _detect_charuco(spec: TargetSpec, name: str, grey: NDArray[np.uint8]) -> Detection:
    board = spec.charuco_board()
    detector = cv2.aruco.CharucoDetector(board)
    corners, ids, _mc, _mi = detector.detectBoard(grey)
    n = 0 if ids is None else len(ids)
    if n < MIN_CHARUCO_CORNERS:
        _flipped, fids, _a, _b = detector.detectBoard(np.ascontiguousarray(grey[:, ::-1]))
        if fids is not None and len(fids) >= max(MIN_CHARUCO_CORNERS, 2 * n):
            raise TargetNotFoundError(
                f"{name}: the image is MIRRORED (the board decodes only when flipped left to "
                "right): the camera or its driver flips the image; turn that off (e.g. "
                "`v4l2-ctl --set-ctrl horizontal_flip=0`) and take the images again"
            )
        raise TargetNotFoundError(
            f"{name}: only {n} ChArUco corners found (need {MIN_CHARUCO_CORNERS}); check "
            "--board (squares), --marker-m and --dictionary, and keep the board in view"
        )
    assert corners is not None and ids is not None
    all_corners = np.asarray(board.getChessboardCorners(), dtype=np.float64)
    w, h = spec.size_m
    obj = all_corners[np.asarray(ids).ravel()] - np.array([w / 2, h / 2, 0.0])
    return Detection(name, np.asarray(corners, dtype=np.float64).reshape(-1, 2), (obj,))
