"""``rcs bounds``: the raw turnover bounds (eq 26, 28, 29) at one attitude and speed."""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import replace

from common.cli import UsageError
from rcs.config import load_rcs_config
from vehicle import bounds_at


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--roll-deg", type=float, required=True, help="roll, positive = left side up"
    )
    parser.add_argument(
        "--pitch-deg", type=float, required=True, help="pitch, positive = nose down"
    )
    parser.add_argument(
        "--v-mps", type=float, required=True, help="translational speed; negative = reversing"
    )
    parser.add_argument("--cg-height-m", type=float, help="CG height (default: from the config)")
    parser.add_argument("--config", help="RCS config file for the vehicle parameters")
    parser.add_argument("--json", action="store_true", help="print the DESIGN.md §6 JSON object")


def run(args: argparse.Namespace) -> int:
    for name in ("roll_deg", "pitch_deg", "v_mps", "cg_height_m"):
        value = getattr(args, name)
        if value is not None and not math.isfinite(value):
            raise UsageError(f"--{name.replace('_', '-')} must be a finite number, got {value}")
    if not -90 < args.roll_deg < 90 or not -90 < args.pitch_deg < 90:
        raise UsageError("--roll-deg and --pitch-deg must lie strictly between -90 and 90")
    params = load_rcs_config(args.config).vehicle
    if args.cg_height_m is not None:
        if args.cg_height_m <= 0:
            raise UsageError(f"--cg-height-m must be positive, got {args.cg_height_m}")
        params = replace(params, cg_height_m=args.cg_height_m)
    b = bounds_at(params, math.radians(args.roll_deg), math.radians(args.pitch_deg), args.v_mps)
    result = {
        "a_lb": b.a_lb,
        "a_ub": b.a_ub,
        "vw_lb": b.vw_lb,
        "vw_ub": b.vw_ub,
        "omega_lb_dps": math.degrees(b.omega_lb_rad_s),
        "omega_ub_dps": math.degrees(b.omega_ub_rad_s),
        "pitch_case": b.pitch_case.value,
        "roll_region": b.roll_region.value,
    }
    if args.json:
        print(json.dumps(result))
        return 0
    print(
        f"roll {args.roll_deg:+.1f} deg, pitch {args.pitch_deg:+.1f} deg, v {args.v_mps:+.2f} m/s, "
        f"CG height {params.cg_height_m:.2f} m"
    )
    print(
        f"  acceleration   a  in [{b.a_lb:+.3f}, {b.a_ub:+.3f}] m/s^2   -> pitch case {b.pitch_case.value}"
    )
    print(f"  lateral load  vw  in [{b.vw_lb:+.3f}, {b.vw_ub:+.3f}] m/s^2")
    print(
        f"  turn rate  omega  in [{result['omega_lb_dps']:+.1f}, {result['omega_ub_dps']:+.1f}] deg/s"
        f"   -> roll region {b.roll_region.value}"
    )
    if b.static_nogo:
        print("  statically unstable: the vehicle tips here even standing still (no-go)")
    return 0
