"""End to end: the robot-side envelope in the real two-process system over 127.0.0.1.

`rcs run --headless --script SCENARIO --supervisor none` drives a hazardous shipped scenario
against `mas run --sim SCENARIO`. With the envelope on (the default of `mas run`) the robot must
not turn over; with it off (`mas run --unsafe`) it must. The vehicle's truth comes from the MAS's
`--report` (DESIGN.md §6 fields plus `envelope_interventions` / `envelope_active_s`).

Skipped until both daemons exist (`mas run`: branch masd; `rcs run`: branch rcsd). The test
assumes their documented flags: `--config FILE`, `--report FILE`, `--sim SCENARIO`,
`--headless --script SCENARIO`, `--supervisor MODE`, `--unsafe`; the integrator adjusts it if
those land differently. The virtual-time version is tests/safety/test_virtual_time.py.
"""

from __future__ import annotations

import json
import socket
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[2]
SCENARIO = ROOT / "sim" / "scenarios" / "steep-descent.toml"  # 8 s; `none` pitches over
BIN = Path(sys.executable).parent

pytestmark = pytest.mark.e2e


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _run_pair(tmp: Path, *, unsafe: bool) -> dict[str, Any]:
    key = tmp / "link.key"
    if not key.exists():
        subprocess.run([str(BIN / "rcs"), "keygen", str(key)], check=True, timeout=30)
    port = _free_udp_port()
    mas_cfg, rcs_cfg = tmp / "mas.toml", tmp / "rcs.toml"
    mas_cfg.write_text(f'[link]\nlisten = "127.0.0.1:{port}"\nkey_file = "{key}"\n')
    rcs_cfg.write_text(f'[link]\npeer = "127.0.0.1:{port}"\nkey_file = "{key}"\n')
    report = tmp / ("mas-unsafe.json" if unsafe else "mas.json")
    mas_cmd = [str(BIN / "mas"), "run", "--config", str(mas_cfg), "--sim", str(SCENARIO)]
    mas_cmd += ["--report", str(report)] + (["--unsafe"] if unsafe else [])
    rcs_cmd = [str(BIN / "rcs"), "run", "--config", str(rcs_cfg), "--headless"]
    # --unsafe on the RCS too: it cannot tell a simulator from a robot (rcs run refuses `none`)
    rcs_cmd += ["--script", str(SCENARIO), "--supervisor", "none", "--unsafe"]
    mas = subprocess.Popen(mas_cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        rcs = subprocess.run(rcs_cmd, check=False, capture_output=True, text=True, timeout=60)
        assert rcs.returncode == 0, rcs.stderr[-2000:]
        if (
            mas.poll() is None
        ):  # still upright: the operator is done, stop the MAS (report on SIGTERM)
            mas.terminate()
        mas.wait(timeout=30)
    finally:
        if mas.poll() is None:
            mas.terminate()
            mas.wait(timeout=10)
    assert report.exists(), mas.stderr.read()[-2000:] if mas.stderr else "no MAS report"
    out: dict[str, Any] = json.loads(report.read_text())
    return out


def test_envelope_saves_none_and_unsafe_does_not(tmp_path):
    """With the envelope the unsupervised robot stays upright; with --unsafe it pitches over."""
    safe = _run_pair(tmp_path, unsafe=False)
    assert safe["turnover"] is False and safe["envelope_interventions"] > 0
    unsafe = _run_pair(tmp_path, unsafe=True)
    assert unsafe["turnover"] is True and unsafe["envelope_interventions"] == 0
