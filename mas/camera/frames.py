"""Camera frames and colour-to-grey conversion (pure numpy)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

GreyImage = NDArray[np.uint8]
Channel = Literal["grey", "red"]


@dataclass(frozen=True, eq=False)
class Frame:
    """One captured frame: a 2-D uint8 grey image, its capture time and sequence number.

    ``t_capture_s`` is on the source's clock (time.monotonic for real cameras); ``seq`` counts
    frames from 1 and never repeats within a source, so a consumer can tell a new frame from
    the one it already processed.
    """

    image: GreyImage
    t_capture_s: float
    seq: int


def to_grey(image: NDArray[np.generic], channel: Channel = "grey") -> GreyImage:
    """A contiguous 2-D uint8 image from a grey, BGR or BGRA frame (OpenCV's channel order).

    ``red`` takes the red channel, where a red laser is brightest against the background;
    ``grey`` is the ITU-R BT.601 luma. 16-bit frames are scaled to 8 bits.
    """
    img = np.asarray(image)
    if img.dtype == np.uint16:
        img = (img >> 8).astype(np.uint8)
    elif img.dtype != np.uint8:
        raise ValueError(f"camera frame: expected 8- or 16-bit pixels, got {img.dtype}")
    if img.ndim == 3 and img.shape[2] == 1:
        img = img[:, :, 0]
    if img.ndim == 2:
        return np.ascontiguousarray(img)
    if img.ndim != 3 or img.shape[2] not in (3, 4):
        raise ValueError(f"camera frame: expected grey, BGR or BGRA, got shape {img.shape}")
    if channel == "red":
        return np.ascontiguousarray(img[:, :, 2])
    b = img[:, :, 0].astype(np.uint16)
    g = img[:, :, 1].astype(np.uint16)
    r = img[:, :, 2].astype(np.uint16)
    luma = (77 * r + 150 * g + 29 * b + 128) >> 8  # weights sum to 256
    return luma.astype(np.uint8)
