"""``mas calibrate extrinsics --images GLOB --target-center-m X,Y --board ... --config F``.

The camera pose in {B} from a checkerboard or ChArUco board lying flat on the floor at a
measured position. Writes ``[sensor_head.extrinsics]``.
"""

from __future__ import annotations

import argparse
import dataclasses
import math

from common.cli import UsageError
from mas.calibrate import images as image_files
from mas.calibrate.common_args import (
    add_common,
    calibration_error,
    finish,
    parse_floats,
    setup_logging,
)
from mas.calibrate.config_update import current_config
from mas.calibrate.extrinsics import ExtrinsicsResult, Placement, calibrate_extrinsics
from mas.calibrate.intrinsics_cmd import parse_board
from mas.calibrate.targets import DICTIONARIES, TargetNotFoundError, TargetSpec, detect
from mas.perception.calibration import CalibrationError
from mas.perception.geometry import Extrinsics


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_common(parser)
    parser.add_argument(
        "--target",
        choices=("checkerboard", "charuco"),
        default="checkerboard",
        help="the board on the floor (default checkerboard)",
    )
    parser.add_argument(
        "--board",
        required=True,
        metavar="COLSxROWS",
        help="checkerboard: inner corners (a board of 10x7 squares is 9x6); charuco: squares",
    )
    parser.add_argument("--square-m", type=float, required=True, help="square side in metres")
    parser.add_argument("--marker-m", type=float, help="charuco: marker side in metres")
    parser.add_argument(
        "--dictionary",
        choices=sorted(DICTIONARIES),
        default="4X4_50",
        help="charuco: the ArUco dictionary the board was generated with (default 4X4_50)",
    )
    parser.add_argument(
        "--target-center-m",
        required=True,
        metavar="X,Y[,Z]",
        help="centre of the board's square grid in {B} (X ahead of the base origin, Y to the "
        "left, Z the board's top surface; default Z 0 = on the floor)",
    )
    parser.add_argument(
        "--target-yaw-deg",
        type=float,
        default=-90.0,
        help="direction of the board's x axis (along COLS; ChArUco: left to right on the "
        "print) counter-clockwise from straight ahead; default -90 = towards the robot's "
        "right, the print readable from behind the robot",
    )
    parser.add_argument(
        "--accept-unusual-pose",
        action="store_true",
        help="write the result even if the camera pose looks implausible",
    )


def target_spec(args: argparse.Namespace) -> TargetSpec:
    grid = parse_board(args.board)
    if not (math.isfinite(args.square_m) and args.square_m > 0):
        raise UsageError(f"--square-m: expected a positive length in metres, got {args.square_m}")
    if args.target == "checkerboard":
        if grid[0] == grid[1]:
            raise UsageError(
                "--board: a square grid of corners looks the same turned by 90 deg; use a "
                "board with different COLS and ROWS (e.g. 7x5 inner corners)"
            )
        return TargetSpec("checkerboard", grid, args.square_m)
    if args.marker_m is None or not (0 < args.marker_m < args.square_m):
        raise UsageError("--marker-m: a charuco board needs its marker side, smaller than a square")
    return TargetSpec("charuco", grid, args.square_m, args.marker_m, args.dictionary)


def run(args: argparse.Namespace) -> int:
    setup_logging(args)
    spec = target_spec(args)
    centre = parse_floats(args.target_center_m, "--target-center-m")
    if len(centre) not in (2, 3):
        raise UsageError("--target-center-m: expected X,Y or X,Y,Z in metres")
    if not math.isfinite(args.target_yaw_deg):
        raise UsageError("--target-yaw-deg: expected a finite angle in degrees")
    placement = Placement(
        (centre[0], centre[1], centre[2] if len(centre) == 3 else 0.0),
        math.radians(args.target_yaw_deg),
    )
    cfg = current_config(args.config)
    images = image_files.load_all(image_files.expand(args.images), cfg.camera.channel)
    h, w = images[0][1].shape
    try:
        intrinsics = cfg.sensor_head.head_for(w, h).intrinsics
    except ValueError as e:
        raise UsageError(str(e)) from None
    detections, missing = [], []
    for name, grey in images:
        try:
            detections.append(detect(spec, name, grey))
        except TargetNotFoundError as e:
            if "MIRRORED" in str(e):
                raise UsageError(str(e)) from None
            missing.append(str(e))
    if not detections:
        raise UsageError(missing[0] if len(missing) == 1 else f"{missing[0]} (and in every image)")
    try:
        result = calibrate_extrinsics(intrinsics, detections, placement)
    except CalibrationError as e:
        raise calibration_error(e) from None
    _report(result, cfg.sensor_head.extrinsics, missing)
    if result.problems and not args.accept_unusual_pose:
        raise UsageError(
            "refusing an implausible camera pose: "
            + "; ".join(result.problems)
            + " (--accept-unusual-pose writes it anyway)"
        )
    new = dataclasses.replace(cfg.sensor_head, extrinsics=result.extrinsics)
    return finish(args, new, "extrinsics")


def _report(result: ExtrinsicsResult, old: Extrinsics, missing: list[str]) -> None:
    e = result.extrinsics
    t = e.t()
    print(
        f"camera pose from {len(result.views)} images, {sum(v.corners for v in result.views)} corners:"
    )
    for v in result.views:
        print(f"    {v.name}: {v.corners} corners, {v.rms_px:.3f} px RMS")
    for m in missing:
        print(f"    skipped: {m}")
    print(f"  reprojection error {result.rms_px:.3f} px RMS, {result.max_px:.3f} px max")
    print(
        f"  corners on the floor through the result: {result.floor_rms_mm:.1f} mm RMS, "
        f"{result.floor_max_mm:.1f} mm max"
    )
    print(
        f"  eq 6: theta_bc {result.camera_pitch_deg:.2f} deg (optical axis below horizontal), "
        f"l_bc {t[0]:.4f} m, h_bc {t[2]:.4f} m"
    )
    print(
        f"  also: lateral offset {t[1] * 1e3:+.1f} mm, yaw {result.camera_yaw_deg:+.2f} deg, "
        f"roll {result.camera_roll_deg:+.2f} deg"
    )
    if abs(result.camera_roll_deg) > 90:
        print("  note: the image is upside down (camera mounted rotated); fine if intended")
    moved = float(((e.t() - old.t()) ** 2).sum() ** 0.5)
    cos = (float((e.r() @ old.r().T).trace()) - 1.0) / 2.0
    turned = math.degrees(math.acos(max(-1.0, min(1.0, cos))))
    print(f"  change from the configured pose: {turned:.2f} deg, {moved * 1e3:.1f} mm")
    for p in result.problems:
        print(f"  PROBLEM: {p}")
    print(
        "  note: `mas calibrate laser-plane --floor` uses this pose; re-run it after changing "
        "the extrinsics"
    )
