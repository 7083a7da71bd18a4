"""``mas calibrate time-offset --recording RUN.mcap --config F`` (or ``--set-s D``).

Estimates ``[sensor_sync] imu_delay_s`` from a MAS recording of a drive on flat floor: the
channels ``mas/line`` ({t_s: frame capture time, rows: [...]}) and ``mas/imu`` ({t_s, roll_rad,
pitch_rad}). Writes the result only when it is confident (``--force`` overrides).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from common.cli import UsageError
from common.recorder import RecorderError, read_records
from mas.calibrate.common_args import add_common, finish_keys, setup_logging
from mas.calibrate.config_update import current_config
from mas.calibrate.time_offset import (
    IMU_CHANNEL,
    LINE_CHANNEL,
    DelayEstimate,
    TimeOffsetError,
    estimate_delay,
    line_pitch,
)
from mas.config import MasConfig
from mas.perception.geometry import SensorHead

TABLE = "sensor_sync"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_common(parser, images=False)
    how = parser.add_mutually_exclusive_group(required=True)
    how.add_argument("--recording", type=Path, help="MCAP recording with mas/line and mas/imu")
    how.add_argument("--set-s", type=float, help="set imu_delay_s by hand (seconds)")
    parser.add_argument(
        "--max-lag-s", type=float, default=0.5, help="largest delay searched (default 0.5)"
    )
    parser.add_argument(
        "--highpass-s",
        type=float,
        default=2.0,
        help="motion slower than this is ignored (default 2 s)",
    )
    parser.add_argument("--force", action="store_true", help="write even a low-confidence estimate")


def run(args: argparse.Namespace) -> int:
    setup_logging(args)
    cfg = current_config(args.config)
    if args.set_s is not None:
        if not (math.isfinite(args.set_s) and abs(args.set_s) <= 1.0):
            raise UsageError("--set-s: expected a delay within +-1 s")
        print(f"imu_delay_s set by hand to {args.set_s:+.4f} s")
        return finish_keys(args, TABLE, {"imu_delay_s": float(args.set_s)}, "time-offset")
    if not (math.isfinite(args.max_lag_s) and 0.01 <= args.max_lag_s <= 1.0):
        raise UsageError("--max-lag-s: expected 0.01 to 1")
    if not (math.isfinite(args.highpass_s) and 0.2 <= args.highpass_s <= 30):
        raise UsageError("--highpass-s: expected 0.2 to 30")
    frame_t, frame_pitch, imu_t, imu_pitch = load_recording(args.recording, cfg)
    try:
        est = estimate_delay(
            frame_t,
            frame_pitch,
            imu_t,
            imu_pitch,
            max_lag_s=args.max_lag_s,
            highpass_s=args.highpass_s,
        )
    except TimeOffsetError as e:
        raise UsageError(f"{args.recording}: {e}") from None
    _report(est, cfg.sensor_sync.imu_delay_s)
    if not est.confident and not args.force:
        raise UsageError(
            "not confident: " + "; ".join(est.problems) + " (--force writes it anyway)"
        )
    return finish_keys(args, TABLE, {"imu_delay_s": round(est.delay_s, 5)}, "time-offset")


def _head(cfg: MasConfig, width: int) -> SensorHead:
    k = cfg.sensor_head.intrinsics
    if width == cfg.camera.width_px:
        height = cfg.camera.height_px
    else:
        height = round(width * k.height_px / k.width_px)
    try:
        return cfg.sensor_head.head_for(width, height)
    except ValueError as e:
        raise UsageError(str(e)) from None


def load_recording(
    path: Path, cfg: MasConfig
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(frame times, line-implied pitch, inclinometer times, inclinometer pitch)."""
    frame_t: list[float] = []
    frame_pitch: list[float] = []
    imu_t: list[float] = []
    imu_pitch: list[float] = []
    head: SensorHead | None = None
    try:
        for channel, _t_ns, msg in read_records(path):
            if channel == LINE_CHANNEL:
                rows = msg.get("rows")
                t = msg.get("t_s")
                if not isinstance(rows, list) or not isinstance(t, (int, float)) or not rows:
                    continue
                r = np.array([np.nan if v is None else float(v) for v in rows])
                if head is None or head.intrinsics.width_px != r.size:
                    head = _head(cfg, r.size)
                pts = head.triangulate(np.arange(r.size, dtype=np.float64), r)
                frame_t.append(float(t))
                frame_pitch.append(line_pitch(pts))
            elif channel == IMU_CHANNEL:
                t, p = msg.get("t_s"), msg.get("pitch_rad")
                if isinstance(t, (int, float)) and isinstance(p, (int, float)):
                    imu_t.append(float(t))
                    imu_pitch.append(float(p))
    except RecorderError as e:
        raise UsageError(str(e)) from None
    if not frame_t or not imu_t:
        raise UsageError(
            f"{path}: needs channels {LINE_CHANNEL!r} and {IMU_CHANNEL!r} (found "
            f"{len(frame_t)} line and {len(imu_t)} inclinometer messages); record with the MAS"
        )
    return np.array(frame_t), np.array(frame_pitch), np.array(imu_t), np.array(imu_pitch)


def _report(est: DelayEstimate, old: float) -> None:
    print(f"time offset from {est.frames_used} frames and {est.imu_samples} inclinometer samples:")
    if est.frames_skipped:
        print(f"  {est.frames_skipped} frames skipped (no straight line on flat floor)")
    print(
        f"  imu_delay_s {est.delay_s * 1e3:+.1f} ms +- {est.uncertainty_s * 1e3:.1f} ms "
        f"(correlation {est.correlation:.3f}, pitch motion {est.excitation_deg:.2f} deg RMS)"
    )
    if est.segment_delays_s:
        parts = ", ".join(f"{d * 1e3:+.1f}" for d in est.segment_delays_s)
        print(f"  parts of the recording: {parts} ms")
    print(f"  change from the configured {old * 1e3:+.1f} ms: {(est.delay_s - old) * 1e3:+.1f} ms")
    print(f"  confidence: {'high' if est.confident else 'LOW'}")
    for p in est.problems:
        print(f"  problem: {p}")
