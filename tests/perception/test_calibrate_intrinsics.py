"""Intrinsics from rendered checkerboards with known lens and distortion."""

import cv2
import numpy as np
import pytest

from mas.calibrate.intrinsics import calibrate, find_corners
from mas.perception.calibration import CalibrationError
from tests.perception.conftest import BoardSet


def _load(board_images: BoardSet) -> list[tuple[str, np.ndarray]]:
    out = []
    for p in sorted(board_images.directory.glob("*.png")):
        img = cv2.imread(str(p), cv2.IMREAD_GRAYSCALE)
        assert img is not None
        out.append((p.name, img))
    return out


def test_recovers_the_true_lens(board_images):
    """16 views: fx, fy within 1 px, cx, cy within 1.5 px, k1 within 0.01, RMS under 0.2 px."""
    res = calibrate(_load(board_images), board_images.board.inner_corners, 0.025)
    k, t = res.intrinsics, board_images.truth
    assert res.used >= 12 and res.rms_px < 0.2
    assert abs(k.fx_px - t.fx_px) < 1.0 and abs(k.fy_px - t.fy_px) < 1.0
    assert abs(k.cx_px - t.cx_px) < 1.5 and abs(k.cy_px - t.cy_px) < 1.5
    assert abs(k.distortion[0] - t.distortion[0]) < 0.01
    assert abs(k.distortion[1] - t.distortion[1]) < 0.05
    assert k.distortion[4] == 0.0  # k3 fixed by default
    assert (k.width_px, k.height_px) == (320, 240)
    assert all(v.error_px is None or v.error_px < 0.5 for v in res.views)


def test_too_few_usable_images_are_refused(board_images):
    """Fewer views with the board than --min-images: a message saying what to check."""
    images = _load(board_images)[:4]
    with pytest.raises(CalibrationError, match=r"found in \d of 4 images; at least 8"):
        calibrate(images, board_images.board.inner_corners, 0.025)


def test_wrong_board_size_finds_nothing(board_images):
    """Declaring the wrong inner-corner count finds no board and says to check --board."""
    with pytest.raises(CalibrationError, match="check --board"):
        calibrate(_load(board_images), (7, 4), 0.025)


def test_blank_images_are_listed_as_without_board(board_images):
    """Images without a board are reported per image, the rest are used."""
    images = [*_load(board_images), ("blank.png", np.full((240, 320), 128, np.uint8))]
    res = calibrate(images, board_images.board.inner_corners, 0.025)
    blank = next(v for v in res.views if v.name == "blank.png")
    assert not blank.found and blank.error_px is None and "no 9x6 board" in blank.note


def test_bad_view_is_dropped(board_images):
    """A view taken through another lens (a stray image) is dropped, the rest still fit."""
    from dataclasses import replace

    from mas.perception.synthetic import CheckerboardRenderer, board_poses

    images = _load(board_images)
    other = replace(board_images.truth, fx_px=360.0, fy_px=360.0, distortion=(0.25, 0, 0, 0, 0))
    rng = np.random.default_rng(5)
    r, t = board_poses(1, rng, board_images.board)[0]
    stray = ("stray.png", CheckerboardRenderer(other).render(board_images.board, r, t, rng))
    assert find_corners(stray[1], board_images.board.inner_corners) is not None
    res = calibrate([*images, stray], board_images.board.inner_corners, 0.025)
    bad = next(v for v in res.views if v.name == "stray.png")
    assert bad.error_px is None and "dropped" in bad.note
    assert res.rms_px < 0.2
