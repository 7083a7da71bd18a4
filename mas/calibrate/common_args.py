"""Options and output shared by the ``mas calibrate`` subcommands."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

from common.cli import UsageError, add_log_format
from common.logs import configure
from mas.calibrate.config_update import (
    format_changes,
    plan_key_update,
    plan_update,
    write_update,
)
from mas.perception.calibration import CalibrationError
from mas.perception.sensor_head import SensorHeadConfig


def add_common(parser: argparse.ArgumentParser, *, images: bool = True) -> None:
    if images:
        parser.add_argument(
            "--images",
            nargs="+",
            required=True,
            metavar="GLOB",
            help="image files or quoted glob patterns, e.g. 'calib/*.png'",
        )
    parser.add_argument(
        "--config",
        required=True,
        type=Path,
        help="the MAS config to update (created if it does not exist; F.bak keeps the old one)",
    )
    parser.add_argument("--dry-run", action="store_true", help="print the result, write nothing")
    add_log_format(parser)


def setup_logging(args: argparse.Namespace, quiet: str = "warning") -> None:
    """Log at ``quiet`` unless --log-level asks otherwise: the tools print their own results
    (device tools pass "error": a driver's warning would repeat the one-line error)."""
    configure(args.log_format, args.log_level if args.log_level != "info" else quiet)


def parse_floats(text: str, option: str, count: int | None = None) -> list[float]:
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise UsageError(f"{option}: expected comma-separated numbers, got {text!r}") from None
    if not values or not all(math.isfinite(v) for v in values):
        raise UsageError(f"{option}: expected finite numbers, got {text!r}")
    if count is not None and len(values) != count:
        raise UsageError(f"{option}: expected {count} numbers, got {len(values)}")
    return values


def finish(args: argparse.Namespace, new: SensorHeadConfig, command: str) -> int:
    """Print what changes; unless --dry-run write it atomically, keeping F.bak."""
    update = plan_update(args.config, new, command)
    print("changes:" if update.changes else "changes: none")
    if update.changes:
        print("\n".join(format_changes(update.changes)))
    if args.dry_run:
        print(f"dry run: {args.config} not written")
        return 0
    backup = write_update(update)
    where = f" (previous version in {backup})" if backup else " (new file)"
    print(f"wrote [sensor_head] to {args.config}{where}")
    return 0


def finish_keys(args: argparse.Namespace, table: str, values: dict[str, Any], command: str) -> int:
    """Like :func:`finish` for scalar keys of one table (comments in the file are kept)."""
    update = plan_key_update(args.config, table, values, command)
    print("changes:" if update.changes else "changes: none")
    if update.changes:
        print("\n".join(format_changes(update.changes, prefix=table + ".")))
    if args.dry_run:
        print(f"dry run: {args.config} not written")
        return 0
    backup = write_update(update)
    where = f" (previous version in {backup})" if backup else " (new file)"
    print(f"wrote [{table}] to {args.config}{where}")
    return 0


def calibration_error(e: CalibrationError) -> UsageError:
    return UsageError(str(e))
