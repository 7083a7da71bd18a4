"""The laser-image renderer: line position, profile, conditions and agreement with the camera model."""

import math
from dataclasses import replace
from typing import Any

import numpy as np
import pytest

from mas.perception.geometry import CameraIntrinsics, SensorHead, default_sensor_head
from sim.heightmap import Heightmap
from sim.render import Glare, LaserRenderer, RenderConditions
from sim.terrain_features import Noise, Rock
from sim.vehicle import VehicleSim, VehicleState
from tests.sim.conftest import make_terrain
from vehicle import VehicleParams
from vehicle.frames import rotation

P = VehicleParams()
CLEAN = RenderConditions(noise_std=0.0, speckle=0.0, ambient=0.1, laser_peak=120.0)


def _state(terrain: Heightmap, **kw: Any) -> VehicleState:
    return VehicleSim(P, terrain, **kw).state


def test_flat_ground_line_and_truth():
    """On flat ground the line spans most columns at the row where x = 1.05 m projects."""
    terrain = make_terrain()
    head = default_sensor_head()
    frame = LaserRenderer(terrain, CLEAN).render(_state(terrain))
    assert frame.image.shape == (240, 320) and frame.image.dtype == np.uint8
    truth = frame.truth_rows
    assert np.isfinite(truth).sum() >= 270
    _, row, _ = head.project(np.array([[1.05, 0.0, 0.0]]))
    assert np.allclose(truth[np.isfinite(truth)], row[0], atol=1e-6)
    # the drawn peak sits on the truth in every line column
    cols = np.nonzero(np.isfinite(truth))[0]
    assert np.abs(frame.image[:, cols].argmax(axis=0) - truth[cols]).max() <= 0.5 + 1e-9


def test_profile_is_gaussian_with_the_set_width():
    """Across the line the intensity is a Gaussian of line_sigma_px (second moment), centred on the truth."""
    terrain = make_terrain()
    cond = replace(CLEAN, line_sigma_px=1.3, ambient=0.0)
    frame = LaserRenderer(terrain, cond).render(_state(terrain))
    col = 160
    prof = frame.image[:, col].astype(float)
    rows = np.arange(240)
    centre = (prof * rows).sum() / prof.sum()
    sigma = math.sqrt((prof * (rows - centre) ** 2).sum() / prof.sum())
    assert centre == pytest.approx(frame.truth_rows[col], abs=0.05)
    assert sigma == pytest.approx(1.3, abs=0.1)


def test_bright_line_saturates_and_noise_has_its_std():
    """A bright line saturates at 255; the background noise has the std asked for."""
    terrain = make_terrain()
    bright = RenderConditions(noise_std=4.0, laser_peak=400.0)
    frame = LaserRenderer(terrain, bright).render(_state(terrain))
    assert (frame.image[:, 60:260] == 255).sum(axis=0).min() >= 2  # a clipped plateau
    assert frame.image.max() == 255
    quiet = LaserRenderer(terrain, replace(bright, noise_std=0.0)).render(_state(terrain))
    noise = frame.image[:80].astype(float) - quiet.image[:80]  # far from the line
    assert noise.std() == pytest.approx(4.0, rel=0.05)
    assert abs(noise.mean()) < 0.2
    assert quiet.image[150:170, 150:170].mean() == pytest.approx(0.3 * 255, rel=0.03)  # centre


def test_glare_blob_and_band():
    """A glare blob brightens its region to saturation; a band brightens a row range."""
    terrain = make_terrain()
    blob = Glare(kind="blob", col_px=60, row_px=40, radius_px=15, peak=250)
    band = Glare(kind="band", col_px=160, row_px=200, radius_px=5, peak=120)
    frame = LaserRenderer(terrain, replace(CLEAN, glare=(blob, band))).render(_state(terrain))
    assert frame.image[40, 60] == 255
    assert frame.image[200, 20] > frame.image[180, 20] + 80
    assert np.isfinite(frame.truth_rows).sum() >= 270  # the truth is the laser, not the glare


def test_rock_on_the_left_appears_on_the_left_and_lower():
    """A rock left of the path (y > 0) bends the line on the image's left side, downward (nearer)."""
    terrain = make_terrain((Rock((1.0, 0.25), 0.15, 0.12),))
    flat = LaserRenderer(make_terrain(), CLEAN).render(_state(make_terrain())).truth_rows
    rock = LaserRenderer(terrain, CLEAN).render(_state(terrain))
    moved = np.nonzero(np.abs(rock.truth_rows - flat) > 1.0)[0]
    assert moved.size > 10
    assert moved.max() < 160  # left half of the image
    assert np.nanmean(rock.truth_rows[moved] - flat[moved]) > 0  # lower in the image
    pts = rock.points_b[np.isfinite(rock.points_b[:, 0])]
    assert (pts[:, 1][pts[:, 2] > 0.02] > 0).all()  # raised points are on the left in {B}


@pytest.mark.parametrize("distortion", [(0.0,) * 5, (-0.25, 0.08, 0.001, -0.002, 0.0)])
def test_truth_rows_triangulate_onto_the_terrain(distortion):
    """Triangulating every truth pixel with the same camera model lands on the terrain surface."""
    terrain = make_terrain((Noise(0.02, 0.4, seed=4), Rock((1.2, -0.2), 0.2, 0.08)), seed=4)
    base = default_sensor_head()
    head = SensorHead(replace(base.intrinsics, distortion=distortion), base.extrinsics, base.laser)
    sim = VehicleSim(P, terrain, x_m=0.1, y_m=0.05, yaw_rad=0.2)
    st = sim.state
    frame = LaserRenderer(terrain, CLEAN, head).render(st)
    cols = np.nonzero(np.isfinite(frame.truth_rows))[0]
    assert cols.size > 200
    p_b = head.triangulate(cols.astype(float), frame.truth_rows[cols])
    r = rotation(st.roll_rad, st.pitch_rad, st.yaw_rad)
    p_w = p_b @ r.T + st.position_w
    err = np.abs(p_w[:, 2] - terrain.sample(p_w[:, 0], p_w[:, 1]))
    assert np.median(err) < 1e-3 and np.percentile(err, 95) < 3e-3


def test_seeded_and_sized():
    """The same seed gives the same frame, another seed other noise; 640x480 uses the scaled camera."""
    terrain = make_terrain()
    st = _state(terrain)
    a = LaserRenderer(terrain, seed=1).render(st).image
    b = LaserRenderer(terrain, seed=1).render(st).image
    c = LaserRenderer(terrain, seed=2).render(st).image
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    big = LaserRenderer(terrain, RenderConditions(width_px=640, height_px=480)).render(st)
    assert big.image.shape == (480, 640) and np.isfinite(big.truth_rows).sum() > 500
    with pytest.raises(ValueError, match="agree"):
        LaserRenderer(terrain, RenderConditions(width_px=640, height_px=480), default_sensor_head())
    assert isinstance(CameraIntrinsics().width_px, int)


def test_standing_still_reuses_the_line_but_draws_fresh_noise():
    """Frames at one pose share the line (rows, points) and differ in noise; the next pose is
    rendered afresh (as a new renderer would), and a caller editing a frame's points does not
    change the next frame."""
    terrain = make_terrain((Rock(center_m=(1.1, 0.2), radius_m=0.2, height_m=0.1),))
    cond = RenderConditions()
    sim = VehicleSim(P, terrain)
    r = LaserRenderer(terrain, cond, seed=5)
    a = r.render(sim.state)
    a.points_b[:] = 0.0
    b = r.render(sim.state)
    np.testing.assert_array_equal(a.truth_rows, b.truth_rows)
    assert np.isfinite(b.points_b).any() and not (b.points_b == 0.0).all()
    assert (a.image != b.image).any()  # the noise is drawn per frame
    sim.advance(0.5, 0.0, 10)
    moved = r.render(sim.state)
    fresh = LaserRenderer(terrain, cond, seed=5).render(sim.state)
    np.testing.assert_array_equal(moved.truth_rows, fresh.truth_rows)
    np.testing.assert_array_equal(moved.points_b, fresh.points_b)
