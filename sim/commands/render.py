"""``python -m sim render SCENARIO.toml --out FRAME.png [--t-s T | --x-m X --y-m Y --yaw-deg A]``

Renders the laser camera frame the MAS would see with the vehicle at the scenario's start, at
time T of its ground-truth run, or at an explicit pose (resting on the terrain). ``--truth``
also writes the ground-truth line row per column as JSON (null where no line).
"""

from __future__ import annotations

import argparse
import math

from common.cli import EXIT_OK, UsageError
from common.files import atomic_write_bytes, atomic_write_json
from sim.render import LaserRenderer
from sim.scenario import load_scenario
from sim.vehicle import OffMapError, VehicleSim, VehicleState


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scenario", help="scenario TOML file")
    parser.add_argument("--out", required=True, help="PNG file to write")
    parser.add_argument("--t-s", type=float, help="render at this time of the ground-truth run")
    parser.add_argument("--x-m", type=float, help="render at this pose instead (with --y-m)")
    parser.add_argument("--y-m", type=float)
    parser.add_argument("--yaw-deg", type=float, default=0.0)
    parser.add_argument("--truth", help="also write the true line row per column (JSON)")


def _state(args: argparse.Namespace) -> VehicleState:
    s = load_scenario(args.scenario)
    if args.x_m is not None or args.y_m is not None:
        if args.x_m is None or args.y_m is None or args.t_s is not None:
            raise UsageError("give both --x-m and --y-m (and no --t-s) to render at a pose")
        try:
            sim = VehicleSim(
                s.vehicle,
                s.terrain,
                s.motor,
                x_m=args.x_m,
                y_m=args.y_m,
                yaw_rad=math.radians(args.yaw_deg),
            )
        except OffMapError as e:
            raise UsageError(f"{e}") from None
        return sim.state
    if args.t_s is None:
        return VehicleSim(
            s.vehicle,
            s.terrain,
            s.motor,
            x_m=s.start.x_m,
            y_m=s.start.y_m,
            yaw_rad=math.radians(s.start.yaw_deg),
        ).state
    if not 0 <= args.t_s <= s.duration_s:
        raise UsageError(f"--t-s must be within 0..{s.duration_s} (the scenario length)")
    from sim.drive import drive

    rec = drive(s).record
    t = rec["t_s"]
    return rec.state(int(min(range(len(t)), key=lambda j: abs(t[j] - args.t_s))))


def run(args: argparse.Namespace) -> int:
    import cv2  # the PNG writer; only this command needs it

    s = load_scenario(args.scenario)
    frame = LaserRenderer(s.terrain, s.render, seed=s.seed).render(_state(args))
    ok, png = cv2.imencode(".png", frame.image)
    if not ok:
        raise UsageError("could not encode the PNG")
    atomic_write_bytes(args.out, png.tobytes())
    if args.truth:
        rows = [None if math.isnan(r) else round(float(r), 4) for r in frame.truth_rows]
        atomic_write_json(
            args.truth, {"width": len(rows), "height": frame.image.shape[0], "rows": rows}
        )
    return EXIT_OK
