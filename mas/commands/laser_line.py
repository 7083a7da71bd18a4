"""``mas laser-line IMAGE``: run the laser-line extractor on one image and show what it found.

``--json`` prints ``{"width": W, "height": H, "rows": [...]}``: one entry per column, the
sub-pixel row (pixel centres from the top: 12.0 is the centre of the 13th row) or null where
the column has no line. ``--overlay OUT.png`` draws the detection over the image.
"""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from common.cli import UsageError
from mas.camera.frames import to_grey
from mas.config import load_mas_config
from mas.perception.laser_line import ColumnStatus, LaserLine, LaserLineExtractor

IMAGE_HINT = "PNG, JPEG, BMP, TIFF or PGM"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("image", help=f"the camera image ({IMAGE_HINT})")
    parser.add_argument("--config", help="MAS config file ([laser_line] and [camera] channel)")
    parser.add_argument(
        "--method", choices=("default", "paper"), help="override [laser_line] method"
    )
    parser.add_argument("--json", action="store_true", help="print the rows as JSON")
    parser.add_argument(
        "--overlay", metavar="OUT.png", help="write the detection drawn on the image"
    )


def run(args: argparse.Namespace) -> int:
    cfg = load_mas_config(args.config)
    line_cfg = cfg.laser_line
    if args.method:
        line_cfg = replace(line_cfg, method=args.method)
    raw = read_image(Path(args.image))
    try:
        grey = to_grey(raw, cfg.camera.channel)
        line = LaserLineExtractor(line_cfg)(grey)
    except ValueError as e:
        raise UsageError(f"{args.image}: {e}") from None
    if args.overlay:
        write_overlay(Path(args.overlay), raw, line)
    if args.json:
        rows = [None if math.isnan(r) else round(float(r), 4) for r in line.rows]
        print(json.dumps({"width": int(grey.shape[1]), "height": int(grey.shape[0]), "rows": rows}))
        return 0
    print(summary(args.image, grey, line))
    if args.overlay:
        print(f"overlay written to {args.overlay}")
    return 0


def read_image(path: Path) -> NDArray[Any]:
    """The image at ``path`` as OpenCV loads it, or a UsageError saying what is wrong."""
    if not path.exists():
        raise UsageError(f"{path}: no such file; check the path")
    if path.is_dir():
        raise UsageError(f"{path}: is a directory; give an image file ({IMAGE_HINT})")
    import cv2

    try:
        img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    except cv2.error as e:  # unreadable files can raise inside the decoder
        raise UsageError(
            f"{path}: cannot be decoded ({e}); give an image file ({IMAGE_HINT})"
        ) from None
    if img is None:
        raise UsageError(f"{path}: not a readable image; give an image file ({IMAGE_HINT})")
    if img.dtype not in (np.uint8, np.uint16):
        raise UsageError(f"{path}: {img.dtype} pixels are not supported; save it as 8-bit")
    image: NDArray[Any] = img
    return image


def summary(name: str, grey: NDArray[np.uint8], line: LaserLine) -> str:
    h, w = grey.shape
    valid = line.valid
    n = int(valid.sum())
    status = line.status
    text = [f"{name}: {w}x{h} px, method {line.method}"]
    if n:
        rows = line.rows[valid]
        text.append(
            f"  line in {n}/{w} columns ({100.0 * n / w:.1f} %), rows {rows.min():.2f} to "
            f"{rows.max():.2f}, median confidence {float(np.median(line.confidence[valid])):.2f}"
        )
    else:
        text.append(f"  no line found in any of the {w} columns")
    text.append(
        f"  rejected: {int((status == ColumnStatus.NO_PEAK).sum())} without a peak, "
        f"{int((status == ColumnStatus.TOO_WIDE).sum())} too wide (glare); "
        f"saturated: {int(line.saturated.sum())}"
    )
    return "\n".join(text)


def overlay_image(raw: NDArray[Any], line: LaserLine) -> NDArray[np.uint8]:
    """A BGR copy of the frame with the detected rows in green and rejected columns marked.

    Rejected columns get a tick along the top edge: red for too wide, blue for no peak.
    """
    img = raw if raw.dtype == np.uint8 else (raw >> 8).astype(np.uint8)
    if img.ndim == 2:
        bgr = np.repeat(img[:, :, None], 3, axis=2)
    else:
        bgr = np.ascontiguousarray(img[:, :, :3])
    h = bgr.shape[0]
    out = (bgr // 2).astype(np.uint8)  # dim the scene so the marks stand out
    cols = np.flatnonzero(line.valid)
    rows = np.clip(np.rint(line.rows[cols]).astype(int), 0, h - 1)
    out[rows, cols] = (0, 255, 0)
    tick = max(2, h // 60)
    status = line.status
    out[:tick, status == ColumnStatus.TOO_WIDE] = (0, 0, 255)
    out[:tick, status == ColumnStatus.NO_PEAK] = (255, 0, 0)
    return out


def write_overlay(path: Path, raw: NDArray[Any], line: LaserLine) -> None:
    import cv2

    from common.files import atomic_write_bytes

    ext = path.suffix.lower() or ".png"
    try:
        ok, data = cv2.imencode(ext, overlay_image(raw, line))
    except cv2.error:
        ok = False
    if not ok:
        raise UsageError(f"--overlay {path}: cannot encode '{ext}' images; use a .png name")
    try:
        atomic_write_bytes(path, data.tobytes())
    except OSError as e:
        raise UsageError(
            f"--overlay {path}: cannot write ({e.strerror}); check the directory"
        ) from None
