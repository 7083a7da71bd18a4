"""deploy/ unit files: systemd-analyze verify (where available) and the required settings."""

import configparser
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

DEPLOY = Path(__file__).resolve().parents[2] / "deploy"
SYSTEMD_ANALYZE = shutil.which("systemd-analyze")
VENV_BIN = Path(sys.executable).parent


def parse_unit(text: str) -> dict[str, dict[str, list[str]]]:
    """systemd's ini dialect: repeated keys accumulate, '#'/';' comments, '\\' continuations."""
    sections: dict[str, dict[str, list[str]]] = {}
    current: dict[str, list[str]] | None = None
    pending = ""
    for lineno, raw in enumerate(text.splitlines(), 1):
        line = pending + raw.strip()
        pending = ""
        if line.endswith("\\"):
            pending = line[:-1] + " "
            continue
        if not line or line[0] in "#;":
            continue
        if line.startswith("["):
            assert line.endswith("]"), f"line {lineno}: bad section header {line!r}"
            current = sections.setdefault(line[1:-1], {})
            continue
        assert current is not None, f"line {lineno}: key outside a section"
        key, sep, value = line.partition("=")
        assert sep and re.fullmatch(r"[A-Za-z][A-Za-z0-9]*", key.strip()), (
            f"line {lineno}: {line!r}"
        )
        current.setdefault(key.strip(), []).append(value.strip())
    return sections


def verify(unit: Path, tmp_path: Path, replace: dict[str, str], user: bool = False) -> str:
    """Copy the unit (and its drop-ins) with ExecStart pointed at an existing binary; verify."""
    text = unit.read_text()
    for old, new in replace.items():
        text = text.replace(old, new)
    (tmp_path / unit.name).write_text(text)
    dropins = DEPLOY / f"{unit.name}.d"
    if dropins.is_dir():
        shutil.copytree(dropins, tmp_path / dropins.name)
    env = {**os.environ, "SYSTEMD_UNIT_PATH": f"{tmp_path}:", "SYSTEMD_LOG_COLOR": "0"}
    cmd = [str(SYSTEMD_ANALYZE), "verify", str(tmp_path / unit.name)]
    if user:
        runtime = tmp_path / "xdg"
        runtime.mkdir(mode=0o700)
        env["XDG_RUNTIME_DIR"] = str(runtime)
        cmd.insert(1, "--user")
    proc = subprocess.run(cmd, check=False, capture_output=True, text=True, env=env, timeout=60)
    output = (proc.stdout + proc.stderr).strip()
    assert proc.returncode == 0, output
    return output


@pytest.mark.skipif(SYSTEMD_ANALYZE is None, reason="systemd-analyze is not installed")
def test_mas_service_verifies(tmp_path: Path) -> None:
    """systemd-analyze verify accepts mas.service and its realtime drop-in without a warning."""
    out = verify(
        DEPLOY / "mas.service",
        tmp_path,
        {"/opt/turnover-guard/venv/bin/mas": str(VENV_BIN / "mas")},
    )
    assert out == ""


@pytest.mark.skipif(SYSTEMD_ANALYZE is None, reason="systemd-analyze is not installed")
def test_rcs_user_service_verifies(tmp_path: Path) -> None:
    """systemd-analyze --user verify accepts the RCS user unit without a warning."""
    out = verify(
        DEPLOY / "rcs.service", tmp_path, {"%h/.local/bin/rcs": str(VENV_BIN / "rcs")}, user=True
    )
    assert out == ""


def test_mas_service_required_settings() -> None:
    """mas.service is Type=notify with a watchdog, restart on failure, hardening and devices."""
    unit = parse_unit((DEPLOY / "mas.service").read_text())
    svc = unit["Service"]

    def one(key: str) -> str:
        assert key in svc, f"[Service] {key} missing"
        return svc[key][-1]

    assert one("Type") == "notify"
    assert re.fullmatch(r"\d+(ms|s)?", one("WatchdogSec"))
    assert one("Restart") == "on-failure"
    assert one("ExecStart").endswith("mas run --config /etc/turnover-guard/mas.toml")
    assert one("KillSignal") == "SIGTERM" and one("TimeoutStopSec")
    assert set(one("SupplementaryGroups").split()) >= {"dialout", "video", "input"}
    for key in ("NoNewPrivileges", "PrivateTmp"):
        assert one(key) == "yes"
    assert one("ProtectSystem") in ("strict", "full")
    assert one("ProtectHome") in ("yes", "read-only", "tmpfs")
    assert "PrivateDevices" not in svc, "PrivateDevices hides the serial ports and camera"
    assert "AF_UNIX" in one("RestrictAddressFamilies").split(), "sd_notify needs AF_UNIX"
    allowed = {v.split()[0] for v in svc["DeviceAllow"]}
    assert allowed >= {"char-ttyUSB", "char-ttyACM", "char-video4linux", "char-input"}
    assert "RestrictRealtime" not in svc  # would forbid the realtime option
    assert unit["Install"]["WantedBy"] == ["multi-user.target"]
    text = (DEPLOY / "mas.service").read_text()
    assert re.search(r"^#\s*CPUSchedulingPolicy=fifo", text, re.M), "realtime option missing"


def test_mas_service_gives_numba_a_writable_cache() -> None:
    """Under ProtectSystem=strict the install is read-only: NUMBA_CACHE_DIR points into the
    unit's own CacheDirectory, so compiled kernels survive restarts."""
    svc = parse_unit((DEPLOY / "mas.service").read_text())["Service"]
    env = dict(v.split("=", 1) for line in svc["Environment"] for v in line.split())
    assert svc["CacheDirectory"] == ["turnover-guard"]
    assert env["NUMBA_CACHE_DIR"].startswith("/var/cache/turnover-guard/")


def test_realtime_dropin() -> None:
    """The optional drop-in switches the MAS to SCHED_FIFO with a valid priority."""
    svc = parse_unit((DEPLOY / "mas.service.d" / "realtime.conf").read_text())["Service"]
    assert svc["CPUSchedulingPolicy"] == ["fifo"]
    assert 1 <= int(svc["CPUSchedulingPriority"][0]) <= 99


def test_rcs_units_required_settings() -> None:
    """The RCS user unit notifies and restarts; the desktop launcher opens a terminal console."""
    svc = parse_unit((DEPLOY / "rcs.service").read_text())["Service"]
    assert svc["Type"] == ["notify"] and svc["Restart"] == ["on-failure"]
    desktop = configparser.ConfigParser(interpolation=None)
    desktop.optionxform = str  # type: ignore[assignment,method-assign]
    desktop.read(DEPLOY / "rcs-console.desktop")
    entry = desktop["Desktop Entry"]
    assert entry["Type"] == "Application" and entry["Terminal"] == "true"
    assert "rcs" in entry["Exec"] and " console" in entry["Exec"]
    assert entry["Name"]


@pytest.mark.skipif(
    shutil.which("desktop-file-validate") is None, reason="no desktop-file-validate"
)
def test_desktop_file_validates() -> None:
    """desktop-file-validate accepts the launcher."""
    proc = subprocess.run(
        ["desktop-file-validate", str(DEPLOY / "rcs-console.desktop")],
        check=False,
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
