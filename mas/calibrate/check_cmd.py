"""``mas calibrate check``: verify the calibration with the robot on a flat floor.

Frames come from ``--images``, ``--video``, the configured ``--camera``, or a MAS
``--recording`` (its ``mas/line`` rows and ``mas/imu`` attitude); the current attitude from the
``--inclinometer`` (live), the recording, or ``--attitude-deg`` by hand. Prints the predicted
roll and pitch at D_tr, the laser points' height residual and a verdict per figure. Exit status
0 when every figure passes, 1 otherwise. Writes nothing.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import math
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from common.cli import UsageError, add_log_format
from common.recorder import RecorderError, read_records
from mas.calibrate import images as image_files
from mas.calibrate.common_args import parse_floats, setup_logging
from mas.calibrate.config_update import current_config
from mas.calibrate.flat_check import CheckReport, FrameCheck, Thresholds, check_frame, evaluate
from mas.calibrate.readings import port_config, read_samples
from mas.calibrate.time_offset import IMU_CHANNEL, LINE_CHANNEL
from mas.config import MasConfig
from mas.inclinometer.mount import Mount
from mas.perception.laser_line import LaserLineExtractor

FloatArray = NDArray[np.float64]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", required=True, type=Path, help="the MAS config to check")
    src = parser.add_mutually_exclusive_group(required=True)
    src.add_argument("--images", nargs="+", metavar="GLOB", help="laser-line images")
    src.add_argument("--video", type=Path, help="a video file of the laser line")
    src.add_argument("--camera", action="store_true", help="frames from the configured camera")
    src.add_argument("--recording", type=Path, help="a MAS recording (mas/line, mas/imu)")
    att = parser.add_mutually_exclusive_group()
    att.add_argument("--attitude-deg", metavar="ROLL,PITCH", help="the robot's attitude by hand")
    att.add_argument("--inclinometer", action="store_true", help="read the configured inclinometer")
    parser.add_argument("--port", help="--inclinometer: this port instead of [inclinometer] port")
    parser.add_argument("--frames", type=int, default=20, help="frames to use (default 20)")
    parser.add_argument(
        "--seconds", type=float, default=2.0, help="--inclinometer reading time (default 2)"
    )
    parser.add_argument(
        "--level-floor",
        action="store_true",
        help="the floor is level: the inclinometer must read 0",
    )
    parser.add_argument(
        "--left-object",
        action="store_true",
        help="a box (>= 2 cm) lies across the LEFT part of the line: check left/right",
    )
    parser.add_argument("--max-angle-deg", type=float, default=Thresholds.max_angle_deg)
    parser.add_argument("--max-height-mm", type=float, default=Thresholds.max_height_mm)
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    add_log_format(parser)


def run(args: argparse.Namespace) -> int:
    setup_logging(args, quiet="error")
    if args.frames < 1:
        raise UsageError("--frames: at least 1")
    cfg = current_config(args.config)
    attitude: tuple[float, float] | None = None
    if args.recording is not None:
        points, attitude = _from_recording(args.recording, cfg, args.frames)
    else:
        points = [_points(cfg, img) for img in _frames(args, cfg)]
    if args.attitude_deg:
        r, p = parse_floats(args.attitude_deg, "--attitude-deg", 2)
        attitude = (math.radians(r), math.radians(p))
    elif args.inclinometer:
        attitude = _inclinometer(cfg, args)
    if attitude is None:
        raise UsageError(
            "give the robot's attitude: --inclinometer (read it), --attitude-deg ROLL,PITCH, "
            "or a --recording with mas/imu"
        )
    v = cfg.vehicle
    frames: list[FrameCheck] = []
    problems: list[str] = []
    for i, pts in enumerate(points):
        try:
            frames.append(
                check_frame(pts, v.track_width_m, v.track_length_m, left_object=args.left_object)
            )
        except ValueError as e:
            problems.append(f"frame {i}: {e}")
    if not frames:
        raise UsageError(problems[0] if problems else "no frames")
    report = evaluate(
        frames,
        attitude[0],
        attitude[1],
        v.track_width_m,
        Thresholds(args.max_angle_deg, args.max_height_mm),
        level_floor=args.level_floor,
        left_object=args.left_object,
    )
    _print(report, problems, v.d_tr_m, args.json)
    return 0 if report.ok else 1


def _points(cfg: MasConfig, image: NDArray[np.uint8]) -> FloatArray:
    h, w = image.shape
    try:
        head = cfg.sensor_head.head_for(w, h)
    except ValueError as e:
        raise UsageError(str(e)) from None
    line = LaserLineExtractor(cfg.laser_line)(image)
    out: FloatArray = head.triangulate(np.arange(w, dtype=np.float64), line.rows.astype(np.float64))
    return out


def _frames(args: argparse.Namespace, cfg: MasConfig) -> list[NDArray[np.uint8]]:
    if args.images:
        imgs = image_files.load_all(image_files.expand(args.images), cfg.camera.channel)
        return [img for _name, img in imgs[: args.frames]]
    from mas.camera import CameraError, open_camera

    if args.video is not None:
        from mas.camera.video_file import VideoFileSource

        src = VideoFileSource(args.video, realtime=False, channel=cfg.camera.channel)
        out = []
        try:
            for k in range(args.frames):
                frame = src.step(float(k))
                if frame is None:
                    break
                out.append(frame.image)
        except CameraError as e:
            raise UsageError(str(e)) from None
        finally:
            src.close()
        if not out:
            raise UsageError(f"{args.video}: no frames decoded")
        return out
    try:
        cam = open_camera(cfg.camera)
        cam.start()
    except CameraError as e:
        raise UsageError(str(e)) from None
    try:
        out, seq = [], 0
        for _ in range(args.frames):
            frame = cam.wait_for(seq, max(1.0, 3 * cfg.camera.stall_timeout_s))
            if frame is None:
                raise UsageError(f"camera {cfg.camera.device}: no new frame; is it streaming?")
            seq = frame.seq
            out.append(frame.image)
        return out
    finally:
        cam.close()


def _inclinometer(cfg: MasConfig, args: argparse.Namespace) -> tuple[float, float]:
    dev = port_config(cfg.inclinometer, args.port)
    samples = asyncio.run(read_samples(dev, args.seconds))
    mount = Mount(cfg.inclinometer.mount)
    body = np.array([mount.to_body(a) for _t, a in samples])
    return float(np.median(body[:, 0])), float(np.median(body[:, 1]))


def _from_recording(
    path: Path, cfg: MasConfig, limit: int
) -> tuple[list[FloatArray], tuple[float, float] | None]:
    points: list[FloatArray] = []
    att: list[tuple[float, float]] = []
    try:
        for channel, _t, msg in read_records(path):
            if channel == LINE_CHANNEL and len(points) < limit:
                rows = msg.get("rows")
                if not isinstance(rows, list) or not rows:
                    continue
                r = np.array([np.nan if x is None else float(x) for x in rows])
                k = cfg.sensor_head.intrinsics
                h = (
                    cfg.camera.height_px
                    if r.size == cfg.camera.width_px
                    else round(r.size * k.height_px / k.width_px)
                )
                try:
                    head = cfg.sensor_head.head_for(r.size, h)
                except ValueError as e:
                    raise UsageError(str(e)) from None
                points.append(head.triangulate(np.arange(r.size, dtype=np.float64), r))
            elif channel == IMU_CHANNEL:
                roll, pitch = msg.get("roll_rad"), msg.get("pitch_rad")
                if isinstance(roll, (int, float)) and isinstance(pitch, (int, float)):
                    att.append((float(roll), float(pitch)))
    except RecorderError as e:
        raise UsageError(str(e)) from None
    if not points:
        raise UsageError(f"{path}: no {LINE_CHANNEL!r} messages")
    a = np.array(att)
    return points, ((float(np.median(a[:, 0])), float(np.median(a[:, 1]))) if att else None)


def _print(report: CheckReport, problems: list[str], d_tr_m: float, as_json: bool) -> None:
    if as_json:
        print(
            json.dumps(
                {
                    "ok": report.ok,
                    "frames": report.frames,
                    "roll_deg": math.degrees(report.roll_rad),
                    "pitch_deg": math.degrees(report.pitch_rad),
                    "predicted_roll_deg": math.degrees(report.predicted_roll_rad),
                    "predicted_pitch_deg": math.degrees(report.predicted_pitch_rad),
                    "height_mean_mm": report.height_mean_mm,
                    "height_rms_mm": report.height_rms_mm,
                    "height_max_mm": report.height_max_mm,
                    "checks": [
                        {
                            "name": v.name,
                            "ok": v.ok,
                            "value": v.value,
                            "limit": v.limit,
                            "fix": v.fix,
                        }
                        for v in report.verdicts
                    ],
                    "skipped_frames": problems,
                }
            )
        )
        return
    print(f"flat-floor check over {report.frames} frames:")
    print(
        f"  predicted at D_tr = {d_tr_m:.2f} m: roll {math.degrees(report.predicted_roll_rad):+.2f}, "
        f"pitch {math.degrees(report.predicted_pitch_rad):+.2f} deg; inclinometer roll "
        f"{math.degrees(report.roll_rad):+.2f}, pitch {math.degrees(report.pitch_rad):+.2f} deg"
    )
    print(
        f"  laser points over the floor: mean {report.height_mean_mm:+.1f} mm, RMS "
        f"{report.height_rms_mm:.1f} mm, worst {report.height_max_mm:.1f} mm"
    )
    for p in problems:
        print(f"  skipped: {p}")
    for v in report.verdicts:
        mark = "pass" if v.ok else "FAIL"
        line = f"  {mark}  {v.name}: {v.value} (limit {v.limit})"
        print(line + ("" if v.ok else f"\n        fix: {v.fix}"))
    print("result: " + ("PASS" if report.ok else "FAIL"))
