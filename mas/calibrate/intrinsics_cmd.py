"""``mas calibrate intrinsics --images GLOB --board COLSxROWS --square-m S --config F``."""

from __future__ import annotations

import argparse
import dataclasses
import re

from common.cli import UsageError
from mas.calibrate import images as image_files
from mas.calibrate.common_args import add_common, calibration_error, finish, setup_logging
from mas.calibrate.config_update import current_config
from mas.calibrate.intrinsics import calibrate
from mas.perception.calibration import CalibrationError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_common(parser)
    parser.add_argument(
        "--board",
        required=True,
        metavar="COLSxROWS",
        help="inner corners of the checkerboard, e.g. 9x6 for a board of 10x7 squares",
    )
    parser.add_argument("--square-m", type=float, required=True, help="square side in metres")
    parser.add_argument(
        "--min-images", type=int, default=8, help="views with the board found (default 8)"
    )
    parser.add_argument(
        "--k3", action="store_true", help="also estimate k3 (wide-angle lenses); default fixed 0"
    )


def parse_board(text: str) -> tuple[int, int]:
    m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", text)
    if not m or min(int(m.group(1)), int(m.group(2))) < 2:
        raise UsageError(
            f"--board: expected inner corners as COLSxROWS (both >= 2), e.g. 9x6, got {text!r}"
        )
    return int(m.group(1)), int(m.group(2))


def run(args: argparse.Namespace) -> int:
    setup_logging(args)
    pattern = parse_board(args.board)
    if not args.square_m > 0:
        raise UsageError(f"--square-m: expected a positive length in metres, got {args.square_m}")
    if args.min_images < 3:
        raise UsageError("--min-images: at least 3 views are needed to calibrate")
    cfg = current_config(args.config)
    images = image_files.load_all(image_files.expand(args.images), cfg.camera.channel)
    try:
        result = calibrate(
            images, pattern, args.square_m, min_images=args.min_images, fix_k3=not args.k3
        )
    except CalibrationError as e:
        raise calibration_error(e) from None
    k = result.intrinsics
    print(f"intrinsics from {result.used} of {len(images)} images ({k.width_px}x{k.height_px}):")
    print(f"  RMS reprojection error {result.rms_px:.3f} px")
    for v in result.views:
        err = f"{v.error_px:.3f} px" if v.error_px is not None else v.note
        print(f"    {v.name}: {err}")
    print(f"  fx {k.fx_px:.2f}  fy {k.fy_px:.2f}  cx {k.cx_px:.2f}  cy {k.cy_px:.2f} px")
    print("  distortion k1 k2 p1 p2 k3: " + " ".join(f"{d:+.5f}" for d in k.distortion))
    if result.rms_px > 1.0:
        print("  warning: RMS over 1 px; check focus, motion blur and the board's flatness")
    print(
        "  note: the laser plane is stored in camera coordinates; re-run "
        "`mas calibrate laser-plane` after changing the intrinsics"
    )
    new = dataclasses.replace(cfg.sensor_head, intrinsics=k)
    return finish(args, new, "intrinsics")
