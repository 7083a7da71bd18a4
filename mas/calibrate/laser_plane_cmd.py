"""``mas calibrate laser-plane --images GLOB --config F (--floor | --board-distances D,...)``."""

from __future__ import annotations

import argparse
import dataclasses
import math

import numpy as np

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
from mas.perception.calibration import (
    CalibrationError,
    LaserPlaneCalibration,
    ground_hit_m,
    laser_plane_from_board,
    laser_plane_from_floor,
    normal_angle_deg,
    offset_change_mm,
    sheet_angle_to_z_c_deg,
)
from mas.perception.geometry import SensorHead
from mas.perception.laser_line import LaserLine, LaserLineExtractor


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_common(parser)
    how = parser.add_mutually_exclusive_group(required=True)
    how.add_argument(
        "--floor",
        action="store_true",
        help="the line on a flat floor, with the camera pose from [sensor_head.extrinsics]",
    )
    how.add_argument(
        "--board-distances",
        metavar="D1,D2,...",
        help="the line on a board perpendicular to the optical axis at these distances (m), "
        "one per image in sorted file order",
    )
    parser.add_argument(
        "--floor-heights-m",
        metavar="H1,H2,...",
        help="--floor: height of the surface under the line in {B} per image (default 0)",
    )
    parser.add_argument(
        "--laser-origin-m",
        metavar="X,Y,Z",
        help="--floor: the emitter's position in {B}; needed when all images share one height",
    )


def run(args: argparse.Namespace) -> int:
    setup_logging(args)
    cfg = current_config(args.config)
    paths = image_files.expand(args.images)
    images = image_files.load_all(paths, cfg.camera.channel)
    h, w = images[0][1].shape
    try:
        head = cfg.sensor_head.head_for(w, h)
    except ValueError as e:
        raise UsageError(str(e)) from None
    extract = LaserLineExtractor(cfg.laser_line)
    lines = [(name, extract(img)) for name, img in images]
    try:
        if args.floor:
            if args.board_distances is not None:
                raise UsageError("give either --floor or --board-distances")
            result = _floor(args, head, lines)
        else:
            if args.floor_heights_m or args.laser_origin_m:
                raise UsageError("--floor-heights-m and --laser-origin-m apply to --floor only")
            distances = parse_floats(args.board_distances, "--board-distances", len(lines))
            views = [(n, ln, d) for (n, ln), d in zip(lines, distances, strict=True)]
            result = laser_plane_from_board(head.intrinsics, views)
    except CalibrationError as e:
        raise calibration_error(e) from None
    old = cfg.sensor_head.laser
    new_head = SensorHead(head.intrinsics, head.extrinsics, result.plane)
    _report(
        result,
        old_angle=normal_angle_deg(old, result.plane),
        old_offset=offset_change_mm(old, result.plane),
        head=new_head,
    )
    new = dataclasses.replace(cfg.sensor_head, laser=result.plane)
    return finish(args, new, "laser-plane")


def _floor(
    args: argparse.Namespace, head: SensorHead, lines: list[tuple[str, LaserLine]]
) -> LaserPlaneCalibration:
    n = len(lines)
    if args.floor_heights_m:
        heights = parse_floats(args.floor_heights_m, "--floor-heights-m", n)
    else:
        heights = [0.0] * n
    origin = None
    if args.laser_origin_m:
        origin = np.array(parse_floats(args.laser_origin_m, "--laser-origin-m", 3))
    views = [(name, line, z) for (name, line), z in zip(lines, heights, strict=True)]
    return laser_plane_from_floor(head, views, origin)


def _report(
    result: LaserPlaneCalibration, *, old_angle: float, old_offset: float, head: SensorHead
) -> None:
    p = result.plane
    fit = result.fit
    print(
        f"laser plane from {len(result.views)} images, {fit.used} points"
        + (f" ({fit.rejected} outliers dropped)" if fit.rejected else "")
        + ":"
    )
    for v, rms in zip(result.views, result.per_view_rms_mm, strict=True):
        print(f"    {v.name}: {v.columns} columns, {rms:.2f} mm RMS")
    print(f"  residuals: {fit.rms_mm:.2f} mm RMS, {fit.max_mm:.2f} mm max")
    print(
        "  normal ({:+.5f}, {:+.5f}, {:+.5f}), offset {:.4f} m (in {{C}}: n . p = d)".format(
            *p.normal, p.offset_m
        )
    )
    print(f"  angle between sheet and Z_c (theta_lp): {sheet_angle_to_z_c_deg(p):.2f} deg")
    hit = ground_hit_m(head)
    if hit is not None and math.isfinite(hit):
        print(f"  meets flat ground {hit:.3f} m ahead of the base origin")
    print(f"  change from the configured plane: {old_angle:.2f} deg, {old_offset:.1f} mm")
