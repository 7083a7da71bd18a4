"""The camera model against OpenCV, eq 7-8 as its special case, handedness, and a round trip."""

import math

import cv2
import numpy as np
import pytest

from mas.perception.geometry import (
    CV_TO_C,
    CameraIntrinsics,
    Extrinsics,
    LaserPlane,
    SensorHead,
    default_sensor_head,
    laser_plane_through,
)
from mas.perception.laser_line import LaserLineExtractor
from mas.perception.synthetic import LineStyle, render_line
from mas.perception.triangulation import (
    paper_b_prime,
    paper_image_coords,
    paper_plane_parameters,
    paper_triangulate_c,
    triangulate_line,
)

LENS = CameraIntrinsics(
    width_px=640,
    height_px=480,
    fx_px=520.0,
    fy_px=515.0,
    cx_px=322.3,
    cy_px=238.9,
    distortion=(-0.28, 0.09, 0.0012, -0.0008, -0.01),
)


def _points_c(n: int = 400, seed: int = 0) -> np.ndarray:
    """Points in {C} spread over the field of view, 0.5-4 m ahead."""
    rng = np.random.default_rng(seed)
    x = rng.uniform(0.5, 4.0, n)
    y = x * rng.uniform(-0.5, 0.5, n)
    z = x * rng.uniform(-0.4, 0.4, n)
    return np.stack([x, y, z], axis=1)


def test_projection_matches_cv2_project_points():
    """project() equals cv2.projectPoints (with {C} = (z, -x, -y) of OpenCV's frame) to 1e-6 px."""
    head = SensorHead(LENS, Extrinsics(), LaserPlane())
    p_c = _points_c()
    p_cv = p_c @ CV_TO_C  # rows: CV_TO_C.T @ p_c
    ref, _ = cv2.projectPoints(
        p_cv, np.zeros(3), np.zeros(3), LENS.matrix(), np.array(LENS.distortion)
    )
    cols, rows, inside = head.project(p_c)
    np.testing.assert_allclose(cols, ref[:, 0, 0], atol=1e-6)
    np.testing.assert_allclose(rows, ref[:, 0, 1], atol=1e-6)
    assert inside.mean() > 0.5


def test_undistortion_matches_cv2_undistort_points():
    """undistort() inverts the model like cv2.undistortPointsIter run to convergence."""
    rng = np.random.default_rng(1)
    px = np.stack([rng.uniform(0, 640, 300), rng.uniform(0, 480, 300)], axis=1)
    ref = cv2.undistortPoints(
        px.reshape(-1, 1, 2),
        LENS.matrix(),
        np.array(LENS.distortion),
        None,
        None,
        criteria=(cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 200, 1e-14),
    )[:, 0, :]
    xd = (px[:, 0] - LENS.cx_px) / LENS.fx_px
    yd = (px[:, 1] - LENS.cy_px) / LENS.fy_px
    x, y = LENS.undistort(xd, yd, iterations=50)
    np.testing.assert_allclose(x, ref[:, 0], atol=1e-7)
    np.testing.assert_allclose(y, ref[:, 1], atol=1e-7)


def test_pixel_ray_pixel_round_trip_with_distortion():
    """A pixel triangulated onto the laser plane projects back onto the same pixel."""
    base = default_sensor_head()
    head = SensorHead(
        CameraIntrinsics(distortion=(-0.2, 0.05, 0.001, 0.0005, 0.0)),
        base.extrinsics,
        base.laser,
    )
    cols = np.linspace(5, 315, 40)
    rows = np.linspace(100, 200, 40)
    pts = head.triangulate(cols, rows)
    assert np.isfinite(pts).all()
    c2, r2, inside = head.project(pts)
    assert inside.all()
    np.testing.assert_allclose(c2, cols, atol=1e-6)
    np.testing.assert_allclose(r2, rows, atol=1e-6)


@pytest.mark.parametrize("laser_above", [True, False])
def test_paper_eq_7_and_8_are_the_undistorted_special_case(laser_above):
    """With no distortion and fx = fy, eq 7 (with b' from eq 8) gives the general model's points."""
    theta_bc = math.radians(30.0)
    l_bc, h_bc, b = 0.2, 0.6, 0.15
    ext = Extrinsics.from_paper(theta_bc, l_bc, h_bc)
    b_signed = b if laser_above else -b  # the laser on the Z_b axis through the camera centre
    laser = laser_plane_through(np.array([l_bc, 0.0, h_bc + b_signed]), 1.2, ext)
    k = CameraIntrinsics(fx_px=300.0, fy_px=300.0)
    head = SensorHead(k, ext, laser)
    theta_lp, b_prime = paper_plane_parameters(laser)
    assert paper_b_prime(b_signed, theta_lp, theta_bc) == pytest.approx(b_prime, abs=1e-12)
    # pixels on the laser line as the camera sees the floor
    floor = np.stack([np.full(50, 1.2), np.linspace(-0.4, 0.4, 50), np.zeros(50)], axis=1)
    cols, rows, inside = head.project(floor)
    assert inside.all()
    u1, u2 = paper_image_coords(cols, rows, k)
    p_c = paper_triangulate_c(u1, u2, 300.0, theta_lp, b_prime)
    np.testing.assert_allclose(p_c, head.triangulate_c(cols, rows), atol=1e-9)
    # eq 6 takes them to {B}: back on the floor where they came from
    p_b = p_c @ ext.r().T + ext.t()
    np.testing.assert_allclose(p_b, floor, atol=1e-9)
    np.testing.assert_allclose(head.triangulate(cols, rows), floor, atol=1e-9)


def test_paper_parameters_need_a_sheet_containing_y_c():
    """A tilted sheet (normal with a Y_c component) is outside eq 7's assumptions."""
    with pytest.raises(ValueError, match="Y_c"):
        paper_plane_parameters(LaserPlane((0.3, 0.2, -0.9), 0.25))


def _opencv_camera_looking_down(
    theta_bc: float, position_b: tuple[float, float, float]
) -> tuple[np.ndarray, np.ndarray]:
    """OpenCV's camera frame built from first principles: x right, y down, z along the axis."""
    z_cv = np.array([math.cos(theta_bc), 0.0, -math.sin(theta_bc)])  # forward and down
    x_cv = np.array([0.0, -1.0, 0.0])  # the robot's right is the image's right
    y_cv = np.cross(z_cv, x_cv)
    r_cv_b = np.stack([x_cv, y_cv, z_cv])  # rows: OpenCV axes in {B}
    return r_cv_b, -r_cv_b @ np.asarray(position_b)


def test_block_under_the_left_track_is_on_the_left():
    """Line pixels of a block on the robot's left, imaged by OpenCV's own model, give y_b > 0."""
    head = default_sensor_head()
    k, ext = head.intrinsics, head.extrinsics
    theta_bc = math.radians(34.0)
    r_cv_b, t_cv = _opencv_camera_looking_down(theta_bc, ext.translation_m)
    # where the sheet crosses a 6 cm block under the left track and the floor elsewhere
    n_b, d_b = head.laser_plane_b()
    y = np.linspace(-0.5, 0.5, 400)
    z = np.where((y > 0.12) & (y < 0.36), 0.06, 0.0)
    x = (d_b - n_b[1] * y - n_b[2] * z) / n_b[0]
    pts_b = np.stack([x, y, z], axis=1)
    rvec, _ = cv2.Rodrigues(r_cv_b)
    px, _ = cv2.projectPoints(pts_b, rvec, t_cv, k.matrix(), np.zeros(5))
    px = px[:, 0, :]
    assert (px[z > 0, 0] < k.cx_px).all()  # OpenCV: the left of the robot is the image left
    # draw those pixels as a line image, detect, triangulate with our model
    rows = np.full(k.width_px, np.nan)
    order = np.argsort(px[:, 0])
    inside = (px[order, 0] >= 0) & (px[order, 0] <= k.width_px - 1)
    cols_in, rows_in = px[order, 0][inside], px[order, 1][inside]
    step = np.abs(np.diff(rows_in)) > 1.0  # do not interpolate across the block's edges
    keep = np.concatenate([[True], ~step]) & np.concatenate([~step, [True]])
    c = np.arange(k.width_px, dtype=float)
    rows = np.interp(c, cols_in[keep], rows_in[keep], left=np.nan, right=np.nan)
    img = render_line(rows, k.height_px, LineStyle(noise_std=1.0), np.random.default_rng(5))
    pts = triangulate_line(head, LaserLineExtractor()(img)).points_b
    raised = pts[:, 2] > 0.03
    assert raised.sum() > 20
    assert (pts[raised, 1] > 0.1).all()  # the block is on the left: y_b > 0
    left = pts[(pts[:, 1] > 0.2) & (pts[:, 1] < 0.28), 2].mean()
    right = pts[(pts[:, 1] < -0.2) & (pts[:, 1] > -0.28), 2].mean()
    roll = math.atan2(left - right, 0.48)  # eq 9 with the tracks at +-0.24 m
    assert roll > 0  # positive roll = left side up


def test_triangulation_round_trip_through_the_extractor():
    """Floor points projected, drawn as a line, detected and triangulated come back within 3 mm."""
    head = SensorHead(
        CameraIntrinsics(distortion=(-0.15, 0.03, 0.0, 0.0, 0.0)),
        default_sensor_head().extrinsics,
        default_sensor_head().laser,
    )
    n_b, d_b = head.laser_plane_b()
    y = np.linspace(-0.8, 0.8, 3000)
    z = 0.04 * np.sin(y * 6.0)  # gentle bumps
    x = (d_b - n_b[1] * y - n_b[2] * z) / n_b[0]
    truth = np.stack([x, y, z], axis=1)
    cols, rows, inside = head.project(truth)
    order = np.argsort(cols[inside])
    c = np.arange(320, dtype=float)
    line_rows = np.interp(c, cols[inside][order], rows[inside][order])
    img = render_line(line_rows, 240, LineStyle(noise_std=2.0), np.random.default_rng(6))
    got = triangulate_line(head, LaserLineExtractor()(img))
    assert got.valid.all()
    want = np.stack(
        [np.interp(c, cols[inside][order], truth[inside][order][:, i]) for i in range(3)], 1
    )
    err = np.linalg.norm(got.points_b - want, axis=1)
    assert np.median(err) < 0.001 and err.max() < 0.003


def test_column_count_mismatch_is_refused():
    """A line from frames of another width cannot be triangulated with this head."""
    line = LaserLineExtractor()(np.zeros((240, 640), np.uint8))
    with pytest.raises(ValueError, match="head_for"):
        triangulate_line(default_sensor_head(), line)
