"""``mas calibrate level --config F``: the inclinometer's zero offsets and mount rotation.

Reads the inclinometer for ``--seconds`` in each pose, prompting between them (Enter to go on):

    level     the robot on a flat spot, its track positions marked on the floor
    nose-up   the front of both tracks on a board (~5 cm), same spot and heading
    left-up   the left track (seen from behind) on the board instead, same spot and heading
    turned    back on the floor, turned 180 deg on the same spot (tracks on the marks)

``--quick`` takes only level and turned (the mount yaw stays as configured and reversed or
swapped axes go undetected). ``--non-interactive`` reads without prompting: from recorded files
(``--files``, one per pose in order, as written by ``--save-dir``) or from ``--port`` sessions
(one port for all poses, or one per pose). Writes ``[inclinometer.mount]``.
"""

from __future__ import annotations

import argparse
import asyncio
import math
from pathlib import Path

from common.cli import UsageError
from mas.calibrate.common_args import add_common, finish_keys, setup_logging
from mas.calibrate.config_update import current_config
from mas.calibrate.level import STEPS, LevelError, LevelResult, calibrate_level, reduce_pose
from mas.calibrate.readings import Sample, load_samples, port_config, read_samples, save_samples
from mas.inclinometer.config import InclinometerConfig

PROMPTS = {
    "level": "Put the robot on a flat spot and mark where its tracks are (tape on the floor).",
    "nose-up": "Raise the FRONT of both tracks onto a board about 5 cm thick (nose up); "
    "same spot, same heading.",
    "left-up": "Move the board under the LEFT track only (left seen from behind); same spot, "
    "same heading.",
    "turned": "Take the board away and turn the robot 180 degrees on the same spot: tracks on "
    "the marks, facing the other way.",
}
DEFAULT_POSES = ("level", "nose-up", "left-up", "turned")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_common(parser, images=False)
    parser.add_argument(
        "--seconds", type=float, default=5.0, help="reading time per pose (default 5)"
    )
    parser.add_argument(
        "--poses",
        default=",".join(DEFAULT_POSES),
        help=f"poses in the order taken (default {','.join(DEFAULT_POSES)}); level and turned "
        "are required",
    )
    parser.add_argument("--quick", action="store_true", help="only the level and turned poses")
    parser.add_argument(
        "--port",
        action="append",
        help="read this serial port instead of [inclinometer] port; repeat for one per pose",
    )
    parser.add_argument(
        "--files", nargs="+", type=Path, help="recorded readings, one file per pose in order"
    )
    parser.add_argument(
        "--non-interactive", action="store_true", help="do not prompt between poses"
    )
    parser.add_argument(
        "--save-dir", type=Path, help="also write each pose's readings to DIR/POSE.jsonl"
    )
    parser.add_argument(
        "--allow-axis-change",
        action="store_true",
        help="accept device axes that differ from [inclinometer.mount] by more than 10 deg",
    )


def parse_poses(args: argparse.Namespace) -> list[str]:
    if args.quick:
        return ["level", "turned"]
    poses = [p.strip() for p in args.poses.split(",") if p.strip()]
    unknown = [p for p in poses if p not in STEPS]
    if unknown or len(set(poses)) != len(poses):
        raise UsageError(
            f"--poses: expected distinct names from {', '.join(STEPS)}, got {args.poses!r}"
        )
    for need in ("level", "turned"):
        if need not in poses:
            raise UsageError(f"--poses: the {need!r} pose is required")
    if poses.index("turned") < max(poses.index(p) for p in poses if p != "turned"):
        raise UsageError("--poses: take the tilted poses before 'turned' (same heading as level)")
    return poses


def run(args: argparse.Namespace) -> int:
    setup_logging(args, quiet="error")
    poses = parse_poses(args)
    if not (math.isfinite(args.seconds) and 0.2 <= args.seconds <= 120):
        raise UsageError("--seconds: expected 0.2 to 120")
    cfg = current_config(args.config)
    if args.files:
        if args.port:
            raise UsageError("give either --files or --port, not both")
        if len(args.files) != len(poses):
            raise UsageError(
                f"--files: {len(args.files)} files for {len(poses)} poses ({', '.join(poses)})"
            )
        samples = {pose: load_samples(f) for pose, f in zip(poses, args.files, strict=True)}
    else:
        ports = args.port or [None]
        if len(ports) not in (1, len(poses)):
            raise UsageError(f"--port: give one port, or one per pose ({len(poses)})")
        if cfg.inclinometer.backend != "serial" and not args.port:
            raise UsageError(
                "[inclinometer] backend is not 'serial'; pass --port with the device's port"
            )
        samples = asyncio.run(_read_all(cfg.inclinometer, poses, ports, args))
    if args.save_dir is not None:
        args.save_dir.mkdir(parents=True, exist_ok=True)
        for pose, s in samples.items():
            save_samples(args.save_dir / f"{pose}.jsonl", s)
        print(f"readings saved in {args.save_dir}/")
    try:
        readings = {pose: reduce_pose(pose, [a for _t, a in s]) for pose, s in samples.items()}
        for r in readings.values():
            print(f"  {r.step}: {r.samples} readings, spread {r.spread_deg:.3f} deg RMS")
        result = calibrate_level(
            readings, cfg.inclinometer.mount, allow_axis_change=args.allow_axis_change
        )
    except LevelError as e:
        raise UsageError(str(e)) from None
    _report(result)
    m = result.mount
    values = {
        "roll_deg": m.roll_deg,
        "pitch_deg": m.pitch_deg,
        "yaw_deg": m.yaw_deg,
        "roll_offset_deg": 0.0,
        "pitch_offset_deg": 0.0,
    }
    return finish_keys(args, "inclinometer.mount", values, "level")


async def _read_all(
    cfg: InclinometerConfig, poses: list[str], ports: list[str | None], args: argparse.Namespace
) -> dict[str, list[Sample]]:
    out: dict[str, list[Sample]] = {}
    for i, pose in enumerate(poses):
        port = ports[i] if len(ports) > 1 else ports[0]
        if not args.non_interactive:
            print(f"\n[{i + 1}/{len(poses)}] {pose}: {PROMPTS[pose]}")
            await asyncio.to_thread(input, "Keep it still and press Enter (Ctrl-C aborts) ")
        dev = port_config(cfg, port)
        print(f"  reading {dev.port} for {args.seconds:g} s ...", flush=True)
        out[pose] = await read_samples(dev, args.seconds)
    return out


def _report(r: LevelResult) -> None:
    m = r.mount
    print("inclinometer mount:")
    print(
        f"  device axes in {{B}}: roll {m.roll_deg:+.3f}, pitch {m.pitch_deg:+.3f}, "
        f"yaw {m.yaw_deg:+.3f} deg (yaw {'measured' if r.yaw_source == 'nose-up' else 'kept from the config'})"
    )
    print(
        f"  the old settings read roll {r.old_level_reading_deg[0]:+.3f}, pitch "
        f"{r.old_level_reading_deg[1]:+.3f} deg on level ground; the new ones read 0"
    )
    print(
        f"  floor at this spot: roll {r.floor_roll_deg:+.3f}, pitch {r.floor_pitch_deg:+.3f} deg "
        "(measured, not part of the result)"
    )
    if r.nose_up_deg is not None:
        print(f"  nose-up tilt {r.nose_up_deg:.2f} deg: axes checked")
    if r.left_up_deg is not None:
        print(f"  left-up tilt {r.left_up_deg:.2f} deg: handedness checked")
    for note in r.notes:
        print(f"  note: {note}")
    print("  the zero offsets are folded into the mount rotation, so they are reset to 0")
