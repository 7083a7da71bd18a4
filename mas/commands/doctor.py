"""``mas doctor [--config F] [--json]``: is this robot ready to run the MAS?

Checks, each with a timeout and, when it fails, the concrete fix:

- ``config``: the file loads (without --config: /etc/turnover-guard/mas.toml);
- ``camera``, ``camera_frames``: the device exists and opens; frames at the configured size and
  at least 80 % of the configured rate;
- ``inclinometer``: the port exists and is read-write; valid readings within 2 s;
- ``motor_controller``: the port exists; ``?FID`` answers (nothing else is sent);
- ``key_file``: the link key is present, mode 0600, 32 bytes;
- ``groups``: video, dialout and input;
- ``udev_rules``: deploy/99-turnover-guard.rules installed;
- ``timing_budget``: T_a (laser line, triangulation, terrain update) measured on a camera frame
  (a rendered one without a camera) against T_s;
- ``systemd_unit``: mas.service installed, its ExecStart present, enabled or not.

A device another process holds open is not probed: held by the running MAS it passes with a
note (probing would steal the daemon's bytes), held by anything else it fails.

Exit status 0 when everything passes, 1 otherwise (2 for bad arguments).
"""

from __future__ import annotations

import argparse
import asyncio
import os
import shlex
from collections.abc import Sequence
from pathlib import Path

from common import doctor
from common.config import ConfigError
from common.doctor import Check, CheckResult, failed, passed
from common.logs import configure
from mas.commands.doctor_devices import MasDevices
from mas.config import MasConfig, load_mas_config

DEFAULT_CONFIG = "/etc/turnover-guard/mas.toml"
UNIT_DIRS = ("/etc/systemd/system", "/lib/systemd/system", "/usr/lib/systemd/system")
UNIT = "mas.service"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    doctor.add_arguments(parser, DEFAULT_CONFIG)


def load(path: str | None) -> tuple[MasConfig | None, CheckResult]:
    """The config and the ``config`` check's result (None when the file is broken)."""
    if path is None:
        if not os.path.exists(DEFAULT_CONFIG):
            return MasConfig(), failed(
                "config",
                f"no {DEFAULT_CONFIG}: checking the built-in defaults",
                f"sudo install -m 0640 -g turnover-guard deploy/mas.example.toml {DEFAULT_CONFIG}, "
                "edit it (docs/deploy.md section 3), or pass --config",
            )
        path = DEFAULT_CONFIG
    try:
        cfg = load_mas_config(path)
    except ConfigError as e:
        return None, failed("config", str(e).split(". Fix: ")[0], e.fix)
    return cfg, passed("config", f"{path} loads")


def checks(cfg: MasConfig) -> list[Check]:
    dev = MasDevices(cfg)
    key = cfg.link.key_file

    async def key_file() -> CheckResult:
        return doctor.check_key_file(key)

    async def groups() -> CheckResult:
        return doctor.check_groups(("video", "dialout", "input"))

    async def udev() -> CheckResult:
        return doctor.check_udev_rules()

    async def unit() -> CheckResult:
        return check_unit()

    return [
        Check("camera", dev.camera, 12.0, "the camera did not answer: replug it, check `dmesg`"),
        Check(
            "inclinometer",
            dev.inclinometer,
            6.0,
            "the inclinometer port did not answer: check the cable and [inclinometer] port",
        ),
        Check(
            "motor_controller",
            dev.motor_controller,
            5.0,
            "the motor controller port did not answer: check the cable and [motors] port",
        ),
        Check("key_file", key_file, 2.0),
        Check("groups", groups, 2.0),
        Check("udev_rules", udev, 2.0),
        Check(
            "timing_budget",
            dev.timing,
            25.0,
            "the cycle is far too slow on this computer: lower the camera resolution",
        ),
        Check("systemd_unit", unit, 2.0),
    ]


def check_unit(directories: Sequence[str] = UNIT_DIRS) -> CheckResult:
    result, path = doctor.check_installed(
        "systemd_unit",
        UNIT,
        directories,
        "sudo install -m 0644 deploy/mas.service /etc/systemd/system/ && sudo systemctl "
        "daemon-reload && sudo systemctl enable --now mas (docs/deploy.md section 5)",
    )
    if path is None:
        return result
    exe = _exec_start(path)
    if exe is not None and not os.access(exe, os.X_OK):
        return failed(
            "systemd_unit",
            f"{path}: ExecStart= runs {exe}, which does not exist or is not executable",
            "install the software there (docs/deploy.md section 2) or edit ExecStart= to "
            "the absolute path of `mas` (`command -v mas`)",
        )
    enabled = any(
        (Path(d) / "multi-user.target.wants" / UNIT).exists()
        for d in (str(path.parent), *directories)
    )
    state = "enabled" if enabled else "installed but not enabled (sudo systemctl enable mas)"
    return passed("systemd_unit", f"{path}: {state}; runs {exe}")


def _exec_start(unit: Path) -> str | None:
    try:
        text = unit.read_text(encoding="utf-8", errors="replace")
    except OSError:
        return None
    for line in text.splitlines():
        if line.strip().startswith("ExecStart="):
            value = line.split("=", 1)[1].strip().lstrip("-@:+!")
            parts = shlex.split(value) if value else []
            return parts[0] if parts else None
    return None


def run(args: argparse.Namespace) -> int:
    configure("console", args.log_level)
    cfg, config_result = load(args.config)
    results = [config_result]
    if cfg is not None:
        results += asyncio.run(doctor.run_checks(checks(cfg)))
    return doctor.report(results, args, "mas doctor")
