"""``rcs bounds``: the raw turnover bounds (eq 26, 28, 29) at one attitude and speed."""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import replace
from pathlib import Path

from common.cli import UsageError
from rcs.config import load_rcs_config
from vehicle import VehicleParams, bounds_at


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--roll-deg", type=float, help="roll, positive = left side up")
    parser.add_argument("--pitch-deg", type=float, help="pitch, positive = nose down")
    parser.add_argument("--v-mps", type=float, help="translational speed; negative = reversing")
    parser.add_argument("--cg-height-m", type=float, help="CG height (default: from the config)")
    parser.add_argument("--config", help="RCS config file for the vehicle parameters")
    parser.add_argument("--json", action="store_true", help="print the DESIGN.md §6 JSON object")
    parser.add_argument(
        "--plot",
        metavar="OUT.png",
        help="instead draw the control-region maps over roll x pitch (Fig. 14 and 17); "
        "--roll-deg/--pitch-deg then only mark a point and --v-mps defaults to 0",
    )
    parser.add_argument(
        "--span-deg", type=float, default=45.0, help="--plot: roll and pitch range +/- (default 45)"
    )


def run(args: argparse.Namespace) -> int:
    for name in ("roll_deg", "pitch_deg", "v_mps", "cg_height_m", "span_deg"):
        value = getattr(args, name)
        if value is not None and not math.isfinite(value):
            raise UsageError(f"--{name.replace('_', '-')} must be a finite number, got {value}")
    if args.plot is None:
        missing = [
            f"--{n}"
            for n in ("roll-deg", "pitch-deg", "v-mps")
            if getattr(args, n.replace("-", "_")) is None
        ]
        if missing:
            raise UsageError(
                f"{', '.join(missing)} required (or --plot OUT.png for the region maps)"
            )
    for name in ("roll_deg", "pitch_deg"):
        value = getattr(args, name)
        if value is not None and not -90 < value < 90:
            raise UsageError("--roll-deg and --pitch-deg must lie strictly between -90 and 90")
    params = load_rcs_config(args.config).vehicle
    if args.cg_height_m is not None:
        if args.cg_height_m <= 0:
            raise UsageError(f"--cg-height-m must be positive, got {args.cg_height_m}")
        params = replace(params, cg_height_m=args.cg_height_m)
    if args.plot is not None:
        return _plot(args, params)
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


def _plot(args: argparse.Namespace, params: VehicleParams) -> int:
    if not 1.0 <= args.span_deg <= 89.0:
        raise UsageError(f"--span-deg must lie in [1, 89], got {args.span_deg}")
    out = Path(args.plot)
    if out.suffix.lower() != ".png":
        raise UsageError(f"--plot writes a PNG; name it *.png, got {out}")
    if out.parent and not out.parent.is_dir():
        raise UsageError(f"--plot: directory {out.parent} does not exist; create it first")
    from rcs.commands.bounds_plot import plot_region_maps

    mark = None
    if args.roll_deg is not None and args.pitch_deg is not None:
        mark = (args.roll_deg, args.pitch_deg)
    drawn = plot_region_maps(
        params, out, v_mps=args.v_mps or 0.0, span_deg=args.span_deg, mark=mark
    )
    if args.json:
        print(json.dumps({"plot": str(out), "regions": drawn}))
    else:
        print(
            f"wrote {out}: Table 2 cases {sorted(drawn['pitch'])}, Table 3 regions {sorted(drawn['roll'])}"
        )
    return 0
