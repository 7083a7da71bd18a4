"""Laser-plane calibration maths on rendered line images with a known plane."""

from pathlib import Path

import cv2
import numpy as np
import pytest

from mas.perception.calibration import (
    CalibrationError,
    board_points_c,
    fit_plane,
    floor_points_c,
    laser_plane_from_board,
    laser_plane_from_floor,
    normal_angle_deg,
    offset_change_mm,
    sheet_angle_to_z_c_deg,
)
from mas.perception.geometry import LaserPlane
from mas.perception.laser_line import LaserLine, LaserLineExtractor
from tests.perception.conftest import true_head


def _lines(directory: Path) -> list[tuple[str, LaserLine]]:
    ex = LaserLineExtractor()
    out = []
    for p in sorted(directory.glob("line_*.png")):
        img = cv2.imread(str(p), cv2.IMREAD_GRAYSCALE)
        assert img is not None
        out.append((p.name, ex(np.asarray(img, np.uint8))))
    return out


def test_fit_plane_recovers_a_noisy_plane():
    """Points with 1 mm noise on a known plane give its normal within 0.2 deg, offset 1 mm."""
    rng = np.random.default_rng(0)
    n = np.array([0.3, 0.05, -0.95])
    n /= np.linalg.norm(n)
    d = 0.27
    u = np.cross(n, [0.0, 1.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(n, u)
    pts = d * n + rng.uniform(-0.5, 0.5, (500, 1)) * u + rng.uniform(-0.3, 0.3, (500, 1)) * v
    pts += rng.normal(0, 0.001, pts.shape) * n
    fit = fit_plane(pts)
    truth = LaserPlane(tuple(n), d)
    assert normal_angle_deg(fit.plane, truth) < 0.2
    assert offset_change_mm(fit.plane, truth) < 1.0
    assert fit.rms_mm == pytest.approx(1.0, rel=0.2)


def test_outliers_are_dropped():
    """A few gross outliers are rejected and do not tilt the plane."""
    rng = np.random.default_rng(1)
    pts = np.stack([rng.uniform(0, 1, 300), rng.uniform(-1, 1, 300), np.full(300, 0.2)], 1)
    pts[:5, 2] += 0.05
    fit = fit_plane(pts)
    assert fit.rejected == 5 and fit.max_mm < 1e-6
    assert normal_angle_deg(fit.plane, LaserPlane((0, 0, 1), 0.2)) < 1e-6


def test_collinear_points_do_not_define_a_plane():
    """Points on one line raise a CalibrationError saying what to add."""
    t = np.linspace(0, 1, 100)[:, None]
    with pytest.raises(CalibrationError, match="one line"):
        fit_plane(t * np.array([[0.1, 1.0, 0.2]]) + np.array([1.0, 0.0, 0.0]))


def test_constrained_fit_passes_through_the_point():
    """With ``through`` the fitted plane contains that point exactly."""
    t = np.linspace(-1, 1, 100)[:, None]
    line = np.array([1.0, 0.0, -0.3]) + t * np.array([0.0, 1.0, 0.0])
    origin = np.array([0.0, 0.0, 0.1])
    fit = fit_plane(line, through=origin)
    n = np.asarray(fit.plane.normal)
    assert n @ origin == pytest.approx(fit.plane.offset_m, abs=1e-12)
    assert fit.max_mm < 1e-9


def test_floor_points_lie_on_the_floor():
    """Rays through floor pixels meet z_b = h exactly where the floor points were."""
    head = true_head()
    floor = np.stack([np.full(20, 1.1), np.linspace(-0.3, 0.3, 20), np.full(20, 0.05)], 1)
    cols, rows, _ = head.project(floor)
    p_c = floor_points_c(head, cols, rows, 0.05)
    p_b = p_c @ head.extrinsics.r().T + head.extrinsics.t()
    np.testing.assert_allclose(p_b, floor, atol=1e-9)


def test_board_points_are_at_the_board_distance():
    """Rays meet the board plane x_c = D."""
    head = true_head()
    p = board_points_c(head.intrinsics, np.array([10.0, 160.0]), np.array([30.0, 200.0]), 0.9)
    np.testing.assert_allclose(p[:, 0], 0.9)


def test_floor_method_recovers_the_plane(floor_images):
    """Lines on floors at 0, 5 and 10 cm give the sheet within 0.1 deg and 1 mm."""
    directory, heights = floor_images
    lines = _lines(directory)
    views = [(n, ln, h) for (n, ln), h in zip(lines, heights, strict=True)]
    head = true_head()
    cal = laser_plane_from_floor(head, views)
    assert normal_angle_deg(cal.plane, head.laser) < 0.1
    assert offset_change_mm(cal.plane, head.laser) < 1.0
    assert cal.fit.rms_mm < 1.0 and len(cal.views) == 3


def test_one_floor_height_needs_the_laser_origin(floor_images):
    """A single height is refused; with the emitter position it recovers the plane."""
    directory, _ = floor_images
    first = _lines(directory)[0]
    head = true_head()
    with pytest.raises(CalibrationError, match="laser-origin-m"):
        laser_plane_from_floor(head, [(first[0], first[1], 0.0)])
    from mas.perception.geometry import DEFAULT_LASER_ORIGIN_M

    cal = laser_plane_from_floor(
        head, [(first[0], first[1], 0.0)], laser_origin_b=np.array(DEFAULT_LASER_ORIGIN_M)
    )
    assert normal_angle_deg(cal.plane, head.laser) < 0.1
    assert offset_change_mm(cal.plane, head.laser) < 1.0


def test_board_method_recovers_the_plane(board_line_images):
    """Lines on a board at three distances give the sheet within 0.1 deg and 1 mm."""
    directory, distances = board_line_images
    lines = _lines(directory)
    head = true_head()
    views = [(n, ln, d) for (n, ln), d in zip(lines, distances, strict=True)]
    cal = laser_plane_from_board(head.intrinsics, views)
    assert normal_angle_deg(cal.plane, head.laser) < 0.1
    assert offset_change_mm(cal.plane, head.laser) < 1.0
    assert sheet_angle_to_z_c_deg(cal.plane) == pytest.approx(
        sheet_angle_to_z_c_deg(head.laser), abs=0.3
    )


def test_board_at_one_distance_is_refused(board_line_images):
    """One distance only fixes a line of the plane."""
    directory, _ = board_line_images
    name, line = _lines(directory)[0]
    with pytest.raises(CalibrationError, match="two or more distances"):
        laser_plane_from_board(true_head().intrinsics, [(name, line, 1.0), (name, line, 1.0)])


def test_image_without_a_line_is_named():
    """An image where the laser is not found names the file and suggests the overlay."""
    dark = LaserLineExtractor()(np.zeros((240, 320), np.uint8))
    with pytest.raises(CalibrationError, match=r"off\.png.*--overlay"):
        laser_plane_from_board(true_head().intrinsics, [("off.png", dark, 1.0), ("b", dark, 2.0)])
