"""Rendered calibration scenes with known ground truth, shared by the calibration tests."""

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import pytest
import structlog

from mas.perception.geometry import (
    CameraIntrinsics,
    SensorHead,
    default_sensor_head,
)
from mas.perception.synthetic import (
    Checkerboard,
    CheckerboardRenderer,
    LineStyle,
    board_line_rows,
    board_poses,
    floor_line_rows,
    render_line,
)


@pytest.fixture(autouse=True)
def _default_logging():
    """CLI commands configure structlog onto pytest's captured stream; undo it afterwards."""
    yield
    structlog.reset_defaults()


TRUE_LENS = CameraIntrinsics(
    width_px=320,
    height_px=240,
    fx_px=305.0,
    fy_px=303.0,
    cx_px=162.0,
    cy_px=117.0,
    distortion=(-0.12, 0.02, 0.001, -0.0005, 0.0),
)


@dataclass(frozen=True)
class BoardSet:
    directory: Path
    board: Checkerboard
    truth: CameraIntrinsics
    count: int


@pytest.fixture(scope="session")
def board_images(tmp_path_factory: pytest.TempPathFactory) -> BoardSet:
    """16 checkerboard views through the true lens, written as PNGs."""
    d = tmp_path_factory.mktemp("boards")
    board = Checkerboard()
    rng = np.random.default_rng(11)
    renderer = CheckerboardRenderer(TRUE_LENS)
    poses = board_poses(16, rng, board)
    for i, (r, t) in enumerate(poses):
        cv2.imwrite(str(d / f"board_{i:02d}.png"), renderer.render(board, r, t, rng))
    return BoardSet(d, board, TRUE_LENS, len(poses))


def true_head() -> SensorHead:
    """The default mount and laser, seen through the distorted true lens."""
    base = default_sensor_head()
    return SensorHead(TRUE_LENS, base.extrinsics, base.laser)


def write_line_images(directory: Path, rows_list: list[np.ndarray], seed: int) -> list[Path]:
    rng = np.random.default_rng(seed)
    paths = []
    for i, rows in enumerate(rows_list):
        p = directory / f"line_{i:02d}.png"
        cv2.imwrite(str(p), render_line(rows, 240, LineStyle(texture_std=4.0), rng))
        paths.append(p)
    return paths


@pytest.fixture(scope="session")
def floor_images(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[float]]:
    """The laser line on flat surfaces at 0, 5 and 10 cm, through the true head."""
    d = tmp_path_factory.mktemp("floor")
    heights = [0.0, 0.05, 0.10]
    head = true_head()
    write_line_images(d, [floor_line_rows(head, z) for z in heights], seed=3)
    return d, heights


@pytest.fixture(scope="session")
def board_line_images(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[float]]:
    """The laser line on a board facing the camera at 0.8, 1.0 and 1.3 m."""
    d = tmp_path_factory.mktemp("boardline")
    distances = [0.8, 1.0, 1.3]
    head = true_head()
    write_line_images(d, [board_line_rows(head, x) for x in distances], seed=4)
    return d, distances
