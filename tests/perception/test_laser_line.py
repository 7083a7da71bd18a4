"""The laser-line extractor: the paper's threshold as written, and the sub-pixel default."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from common.config import ConfigError, from_mapping
from mas.perception.laser_line import (
    ColumnStatus,
    LaserLine,
    LaserLineConfig,
    LaserLineExtractor,
    extract_laser_line,
    paper_line_mask,
)
from mas.perception.synthetic import LineStyle, RenderedFrame, condition_frames, render_line


def _errors(line: LaserLine, frame: RenderedFrame) -> np.ndarray:
    ok = line.valid & frame.expect_line
    return np.abs(line.rows[ok] - frame.truth[ok])


@pytest.fixture(scope="module")
def frames():
    return {size: condition_frames(*size, seed=3) for size in [(320, 240), (640, 480)]}


def test_paper_mask_is_eq_3_to_5():
    """Paper mode sets exactly the pixels at or above their column's maximum (eq 3-5)."""
    img = np.array([[1, 9, 4], [7, 9, 4], [7, 2, 4], [3, 0, 4]], np.uint8)
    expected = np.array(
        [[0, 1, 1], [1, 1, 1], [1, 0, 1], [0, 0, 1]],
        bool,
    )
    np.testing.assert_array_equal(paper_line_mask(img), expected)


def test_paper_rows_are_mean_row_of_the_set_pixels():
    """Paper mode's per-column row is the mean row of that column's set pixels; none is rejected."""
    img = np.array([[1, 9, 4], [7, 9, 4], [7, 2, 4], [3, 0, 4]], np.uint8)
    line = LaserLineExtractor(LaserLineConfig(method="paper"))(img)
    np.testing.assert_allclose(line.rows, [1.5, 0.5, 1.5])
    assert line.method == "paper" and line.valid.all()
    np.testing.assert_array_equal(line.width, [2, 2, 4])


def test_paper_mode_detects_a_clean_line(frames):
    """On a clean frame the paper's threshold finds the line to within a pixel."""
    f = frames[(320, 240)]["clean"]
    line = extract_laser_line(f.image, LaserLineConfig(method="paper"))
    assert np.median(_errors(line, f)) < 1.0


@pytest.mark.parametrize("size", [(320, 240), (640, 480)])
@pytest.mark.parametrize(
    ("condition", "median_px", "p99_px"),
    [
        ("clean", 0.2, 0.3),
        ("dim", 0.2, 0.5),
        ("bright", 0.2, 0.4),
        ("saturated", 0.35, 0.5),
        ("noise", 0.2, 0.5),
        ("glare", 0.2, 0.3),
        ("occlusion", 0.2, 0.3),
    ],
)
def test_default_accuracy_and_detection(frames, size, condition, median_px, p99_px):
    """Each rendered condition: error within target and every visible column detected."""
    f = frames[size][condition]
    line = LaserLineExtractor()(f.image)
    err = _errors(line, f)
    assert np.median(err) <= median_px
    assert np.percentile(err, 99) <= p99_px
    assert line.valid[f.expect_line].mean() >= 0.99


@pytest.mark.parametrize("size", [(320, 240), (640, 480)])
@pytest.mark.parametrize("condition", ["glare", "occlusion", "no_line"])
def test_no_false_points_without_a_line(frames, size, condition):
    """Columns with glare only, an occluded sheet or no line at all give no row."""
    f = frames[size][condition]
    line = LaserLineExtractor()(f.image)
    assert not line.valid[~f.expect_line].any()
    assert (line.confidence[~f.expect_line] == 0).all()


def test_saturated_plateau_of_laser_width_gives_its_centre():
    """A symmetric saturated plateau 5 px wide is located at its centre row exactly."""
    img = np.full((60, 4), 20, np.uint8)
    img[30:35] = 255
    img[29] = img[35] = 140
    line = LaserLineExtractor()(img)
    np.testing.assert_allclose(line.rows, 32.0, atol=1e-4)
    assert line.saturated.all() and (line.status == ColumnStatus.LINE).all()


def test_wide_bright_region_is_rejected_as_too_wide():
    """A flat-topped bright region far wider than the laser has no row (glare, sky)."""
    img = np.full((120, 3), 20, np.uint8)
    img[40:52] = 255
    line = LaserLineExtractor()(img)
    assert not line.valid.any()
    assert (line.status != ColumnStatus.LINE).all()


def test_plateau_wider_than_max_width_is_too_wide():
    """An 8-row saturated plateau, over a 6 px max_width, is reported as TOO_WIDE."""
    img = np.full((120, 3), 20, np.uint8)
    img[40:48] = 255
    line = LaserLineExtractor(LaserLineConfig(max_width_px=6))(img)
    assert not line.valid.any()
    assert (line.status == ColumnStatus.TOO_WIDE).all()


def test_flat_and_dark_columns_have_no_peak():
    """Uniform and all-black columns give NaN rows with the NO_PEAK status, no warnings."""
    img = np.zeros((50, 2), np.uint8)
    img[:, 1] = 90
    with np.errstate(all="raise"):
        line = LaserLineExtractor()(img)
    assert np.isnan(line.rows).all()
    assert (line.status == ColumnStatus.NO_PEAK).all()


def test_faint_hump_on_a_bright_background_is_rejected():
    """A peak only a little above a bright surround (under min_confidence) is not a line."""
    img = np.full((80, 1), 200, np.uint8)
    img[39:42, 0] = [215, 230, 215]
    line = LaserLineExtractor()(img)
    assert np.isnan(line.rows[0]) and line.status[0] == ColumnStatus.NO_PEAK


def test_subpixel_position_tracks_the_true_centre():
    """Noise-free Gaussian lines at fractional rows are located to within 0.05 px."""
    truth = np.linspace(100.0, 101.0, 21)
    img = render_line(truth, 240, LineStyle(noise_std=0.0), np.random.default_rng(0))
    line = LaserLineExtractor()(img)
    np.testing.assert_allclose(line.rows, truth, atol=0.05)


@settings(max_examples=60, deadline=None)
@given(
    height=st.integers(min_value=12, max_value=300),
    width=st.integers(min_value=1, max_value=40),
    frac=st.floats(min_value=0.12, max_value=0.88),
)
def test_any_frame_size_and_position(height, width, frac):
    """Frames of any size (not multiples of the block) find a line anywhere off the border."""
    truth = np.full(width, 2.0 + frac * (height - 5.0))
    img = render_line(truth, height, LineStyle(noise_std=0.0), np.random.default_rng(1))
    line = LaserLineExtractor()(img)
    np.testing.assert_allclose(line.rows, truth, atol=0.1)


@pytest.mark.parametrize("height", [3, 4, 5, 7, 8, 9, 11])
def test_very_short_frames(height):
    """Frames shorter than a block or the window still locate a line in the middle row."""
    img = np.full((height, 6), 10, np.uint8)
    mid = height // 2
    img[mid] = 200
    if height >= 5:
        img[mid - 1] = img[mid + 1] = 100
    line = LaserLineExtractor()(img)
    np.testing.assert_allclose(line.rows, float(mid), atol=1e-4)


def test_results_survive_the_next_frame():
    """A detection keeps its values after the extractor processes another frame."""
    ex = LaserLineExtractor()
    rng = np.random.default_rng(2)
    a = render_line(np.full(32, 50.3), 120, LineStyle(), rng)
    b = render_line(np.full(32, 80.7), 120, LineStyle(), rng)
    first = ex(a)
    ex(b)
    np.testing.assert_allclose(first.rows, 50.3, atol=0.2)
    assert first.confidence.min() > 0.5


def test_non_contiguous_input_is_accepted():
    """A cropped view of a larger frame is handled like a copy."""
    rng = np.random.default_rng(4)
    big = render_line(np.full(64, 40.25), 100, LineStyle(), rng)
    view = big[:, ::2]
    line = LaserLineExtractor()(view)
    np.testing.assert_allclose(line.rows, 40.25, atol=0.2)


@pytest.mark.parametrize(
    ("image", "words"),
    [
        (np.zeros((10, 10, 3), np.uint8), "2-D grey"),
        (np.zeros((10, 10), np.float32), "uint8"),
        (np.zeros((2, 10), np.uint8), "too small"),
    ],
)
def test_bad_images_raise_a_clear_error(image, words):
    """Colour, non-8-bit and tiny images are refused with a message saying what is wrong."""
    with pytest.raises(ValueError, match=words):
        LaserLineExtractor()(image)


def test_config_section_validates():
    """The [laser_line] section rejects unknown methods and out-of-range limits."""
    with pytest.raises(ConfigError, match="method"):
        from_mapping(LaserLineConfig, {"method": "fancy"}, prefix="laser_line")
    with pytest.raises(ConfigError, match="min_contrast"):
        from_mapping(LaserLineConfig, {"min_contrast": 0}, prefix="laser_line")
    cfg = from_mapping(LaserLineConfig, {"max_width_px": 12})
    assert cfg.max_width_px == 12.0


def _band_over(line_row: float | None, seed: int = 0) -> np.ndarray:
    """A 240x320 frame: a saturated glare band over rows 0-50 (the sky), noise, and a line."""
    rng = np.random.default_rng(seed)
    rr = np.arange(240, dtype=np.float64)[:, None]
    img = 60.0 + 250.0 * np.exp(-0.5 * ((rr - 26.0) / 25.0) ** 2) + rng.normal(0, 7, (240, 320))
    if line_row is not None:
        img += 130.0 * np.exp(-0.5 * ((rr - line_row) / 1.2) ** 2)
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


def test_line_below_a_saturated_glare_band_is_found():
    """A saturated band brighter than the line (benign-1-000's sky) does not hide the line below."""
    line = LaserLineExtractor()(_band_over(117.3))
    assert line.valid.mean() > 0.95
    assert np.abs(line.rows[line.valid] - 117.3).max() < 0.3
    assert (line.status[line.valid] == ColumnStatus.LINE).all()


def test_glare_band_without_a_line_gives_no_row():
    """The search past a glare band finds no line in noise alone: no false rows."""
    for seed in range(5):
        assert not LaserLineExtractor()(_band_over(None, seed)).valid.any()
