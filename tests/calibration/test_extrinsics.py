"""`mas calibrate extrinsics`: the camera pose in {B} from a board on the floor, on images
rendered through a known lens and pose; swapped axes, a wrong yaw and a mirrored image are
refused rather than written."""

import math
from pathlib import Path

import numpy as np
import pytest

from mas.calibrate.extrinsics import Placement, camera_angles_deg
from mas.calibrate.targets import TargetSpec
from mas.cli import main
from mas.config import load_mas_config
from mas.perception.geometry import SensorHead, default_sensor_head
from tests.calibration.scenes import (
    TRUE_ANGLES_DEG,
    TRUE_LENS,
    TRUE_POSITION_M,
    config_text,
    render_target_images,
)

CHECKER = TargetSpec("checkerboard", (7, 5), 0.05)
CHARUCO = TargetSpec("charuco", (7, 5), 0.05, 0.037)
RIGHT = math.radians(-90)  # the default --target-yaw-deg


@pytest.fixture
def config(tmp_path: Path) -> Path:
    """A config with the true intrinsics but the default (wrong) camera pose."""
    base = default_sensor_head()
    p = tmp_path / "mas.toml"
    p.write_text(config_text(SensorHead(TRUE_LENS, base.extrinsics, base.laser)))
    return p


def args_for(images: Path, config: Path, spec: TargetSpec, centre: str, *extra: str) -> list[str]:
    out = [
        "calibrate",
        "extrinsics",
        "--images",
        str(images / "*.png"),
        "--config",
        str(config),
        "--target",
        spec.kind,
        "--board",
        f"{spec.grid[0]}x{spec.grid[1]}",
        "--square-m",
        str(spec.square_m),
        "--target-center-m",
        centre,
    ]
    if spec.kind == "charuco":
        out += ["--marker-m", str(spec.marker_m)]
    return out + list(extra)


def pose_errors(config: Path) -> tuple[np.ndarray, np.ndarray]:
    ext = load_mas_config(config).sensor_head.extrinsics
    angles = np.array(camera_angles_deg(ext)) - np.array(TRUE_ANGLES_DEG)
    return angles, (ext.t() - np.array(TRUE_POSITION_M)) * 1e3


@pytest.mark.parametrize(
    ("spec", "width", "angle_tol_deg", "offset_tol_mm"),
    [(CHECKER, 320, 0.1, 2.0), (CHARUCO, 640, 0.2, 3.0)],
    ids=["checkerboard-320", "charuco-640"],
)
def test_camera_pose_recovered_and_written(
    tmp_path, config, capsys, spec, width, angle_tol_deg, offset_tol_mm
):
    """The written pose matches the rendered truth: angles in degrees, offsets in mm."""
    images = tmp_path / "imgs"
    render_target_images(images, spec, Placement((0.95, 0.03, 0.0), RIGHT), width_px=width)
    assert main(args_for(images, config, spec, "0.95,0.03")) == 0, capsys.readouterr().err
    out = capsys.readouterr().out
    assert "theta_bc 34.0" in out and "sensor_head.extrinsics.rotation" in out
    angles, offsets = pose_errors(config)
    assert np.all(np.abs(angles) < angle_tol_deg), angles
    assert np.all(np.abs(offsets) < offset_tol_mm), offsets
    assert "reprojection error" in out and "mm RMS" in out


def test_checkerboard_either_way_round(tmp_path, config, capsys):
    """A checkerboard turned end for end (yaw +90 instead of -90) gives the same pose."""
    images = tmp_path / "imgs"
    render_target_images(images, CHECKER, Placement((0.9, 0.0, 0.0), math.radians(90)))
    assert main(args_for(images, config, CHECKER, "0.9,0")) == 0, capsys.readouterr().err
    angles, offsets = pose_errors(config)
    assert np.all(np.abs(angles) < 0.1) and np.all(np.abs(offsets) < 2.0)


def test_swapped_board_axes_are_refused(tmp_path, config, capsys):
    """The board lies along the robot but the command is told across: refused, file untouched."""
    before = config.read_text()
    images = tmp_path / "imgs"
    render_target_images(
        images, TargetSpec("checkerboard", (5, 7), 0.05), Placement((0.95, 0.0, 0.0), 0.0)
    )
    assert main(args_for(images, config, TargetSpec("checkerboard", (5, 7), 0.05), "0.95,0")) == 2
    err = capsys.readouterr().err
    assert "implausible" in err and "axes are swapped" in err and err.count("\n") == 1
    assert config.read_text() == before


def test_charuco_yaw_wrong_by_half_a_turn_is_refused(tmp_path, config, capsys):
    """A ChArUco board has one labelling: a yaw off by 180 deg puts the camera backwards."""
    images = tmp_path / "imgs"
    render_target_images(images, CHARUCO, Placement((0.95, 0.0, 0.0), RIGHT), width_px=640)
    args = args_for(images, config, CHARUCO, "0.95,0", "--target-yaw-deg", "90")
    assert main(args) == 2
    assert "points backwards" in capsys.readouterr().err


def test_mirrored_image_is_detected(tmp_path, config, capsys):
    """A left-right mirrored camera image: the ChArUco markers decode only flipped; refused."""
    images = tmp_path / "imgs"
    render_target_images(
        images, CHARUCO, Placement((0.95, 0.0, 0.0), RIGHT), width_px=640, count=1, mirror=True
    )
    assert main(args_for(images, config, CHARUCO, "0.95,0")) == 2
    err = capsys.readouterr().err
    assert "MIRRORED" in err and "horizontal_flip" in err


def test_no_board_in_view(tmp_path, config, capsys):
    """A board outside the view: a one-line error naming the image and the fix."""
    images = tmp_path / "imgs"
    render_target_images(images, CHECKER, Placement((0.95, 3.0, 0.0), RIGHT), count=1)
    assert main(args_for(images, config, CHECKER, "0.95,3")) == 2
    err = capsys.readouterr().err
    assert "target_00.png" in err and "no 7x5 checkerboard" in err and err.count("\n") == 1
