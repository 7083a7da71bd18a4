"""Calibration image sets: glob expansion and loading, with errors that name the file."""

from __future__ import annotations

import glob
from pathlib import Path

import cv2
import numpy as np
from numpy.typing import NDArray

from common.cli import UsageError
from mas.camera.frames import Channel, to_grey


def expand(patterns: list[str]) -> list[Path]:
    """Files matching the patterns (quoted globs or plain paths), sorted, without duplicates."""
    found: list[Path] = []
    for pattern in patterns:
        matches = sorted(glob.glob(pattern)) if glob.has_magic(pattern) else [pattern]
        if glob.has_magic(pattern) and not matches:
            raise UsageError(f"--images {pattern!r} matched no files; check the pattern")
        for m in matches:
            p = Path(m)
            if not p.is_file():
                raise UsageError(f"--images: {p} is not a file")
            if p not in found:
                found.append(p)
    if not found:
        raise UsageError("--images: no image files given")
    return found


def load_grey(path: Path, channel: Channel) -> NDArray[np.uint8]:
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise UsageError(f"{path}: not a readable image (PNG, JPEG, BMP, TIFF or PGM)")
    try:
        return to_grey(img, channel)
    except ValueError as e:
        raise UsageError(f"{path}: {e}") from None


def load_all(paths: list[Path], channel: Channel) -> list[tuple[str, NDArray[np.uint8]]]:
    images = [(str(p), load_grey(p, channel)) for p in paths]
    first_name, first = images[0]
    for name, img in images[1:]:
        if img.shape != first.shape:
            raise UsageError(
                f"{name} is {img.shape[1]}x{img.shape[0]} but {first_name} is "
                f"{first.shape[1]}x{first.shape[0]}; use images from one camera setting"
            )
    return images
