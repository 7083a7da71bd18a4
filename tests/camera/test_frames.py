"""Frame conversion: colour to grey, the red channel, 16-bit input, bad shapes."""

import numpy as np
import pytest

from mas.camera.frames import to_grey


def test_red_channel_of_bgr():
    """The red channel is channel 2 of an OpenCV BGR frame."""
    bgr = np.zeros((4, 5, 3), np.uint8)
    bgr[..., 0], bgr[..., 1], bgr[..., 2] = 10, 20, 200
    out = to_grey(bgr, "red")
    assert out.shape == (4, 5) and out.dtype == np.uint8 and out.flags.c_contiguous
    assert (out == 200).all()


def test_luma_weights_and_bgra():
    """Grey is BT.601 luma; the alpha channel of BGRA is ignored."""
    bgra = np.zeros((2, 2, 4), np.uint8)
    bgra[..., 2] = 255  # pure red
    bgra[..., 3] = 17
    assert (to_grey(bgra, "grey") == 77).all()
    white = np.full((2, 2, 3), 255, np.uint8)
    assert (to_grey(white) == 255).all()


def test_grey_and_16_bit_frames():
    """Grey frames pass through; 16-bit frames are scaled to 8 bits."""
    grey = np.arange(12, dtype=np.uint8).reshape(3, 4)
    assert to_grey(grey) is not None and (to_grey(grey) == grey).all()
    deep = np.full((3, 4), 0xABCD, np.uint16)
    assert (to_grey(deep) == 0xAB).all()
    assert to_grey(grey[:, :, None]).shape == (3, 4)


@pytest.mark.parametrize(
    "bad", [np.zeros((3, 4, 2), np.uint8), np.zeros((3, 4), np.float32), np.zeros(5, np.uint8)]
)
def test_bad_frames_raise(bad):
    """Shapes and dtypes that are not images raise ValueError."""
    with pytest.raises(ValueError, match="camera frame"):
        to_grey(bad)
