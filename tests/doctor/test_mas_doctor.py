"""`mas doctor` on this machine (no devices: each fails cleanly with its fix) and against the
inclinometer and motor-controller emulators on ptys and a recorded camera file."""

import json
import math
import os
import time
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest

from mas.cli import main
from mas.commands import doctor as mas_doctor
from mas.commands.doctor_devices import measure_cycle
from mas.config import MasConfig
from mas.inclinometer.mount import Mount
from protocol.keys import generate_key_file
from sim.emulators.inclinometer import InclinometerEmulator
from sim.emulators.motor_controller import PtyMotorController
from tests.calibration.emulator_thread import EmulatorThread

NAMES = [
    "config",
    "camera",
    "inclinometer",
    "motor_controller",
    "key_file",
    "groups",
    "udev_rules",
    "timing_budget",
    "systemd_unit",
]


def doctor_json(
    capsys: pytest.CaptureFixture[str], *args: str
) -> tuple[int, dict[str, dict[str, Any]]]:
    code = main(["doctor", *args, "--json"])
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err and captured.err == ""
    checks = json.loads(captured.out)["checks"]
    assert all(set(c) == {"name", "ok", "detail", "fix"} for c in checks)
    assert all(c["fix"] for c in checks if not c["ok"]), "every failure names its fix"
    return code, {c["name"]: c for c in checks}


def write_config(tmp_path: Path, body: str) -> Path:
    p = tmp_path / "mas.toml"
    p.write_text(body)
    return p


def test_missing_devices_fail_cleanly(tmp_path, capsys):
    """No camera, inclinometer or controller here: each fails with its fix, exit 1."""
    cfg = write_config(
        tmp_path,
        f"""[camera]
device = "{tmp_path}/video7"
[inclinometer]
port = "{tmp_path}/ttyUSB9"
[motors]
port = "{tmp_path}/roboteq"
[link]
key_file = "{tmp_path}/link.key"
""",
    )
    code, checks = doctor_json(capsys, "--config", str(cfg))
    assert code == 1 and set(NAMES) <= set(checks)
    assert checks["config"]["ok"]
    assert "does not exist" in checks["camera"]["detail"] and "v4l2-ctl" in checks["camera"]["fix"]
    assert "does not exist" in checks["inclinometer"]["detail"]
    assert "99-turnover-guard.rules" in checks["motor_controller"]["fix"]
    assert "rcs keygen" in checks["key_file"]["fix"]
    assert "rendered frame" in checks["timing_budget"]["detail"]
    assert "T_s = 100 ms" in checks["timing_budget"]["detail"]


def test_broken_config_is_one_failed_check(tmp_path, capsys):
    """A config with a typo: the config check fails with the key and fix; nothing else runs."""
    cfg = write_config(tmp_path, "[camera]\nwidth = 320\n")
    code, checks = doctor_json(capsys, "--config", str(cfg))
    assert code == 1 and list(checks) == ["config"]
    assert (
        "camera.width" in checks["config"]["detail"] and "did you mean" in checks["config"]["fix"]
    )


def write_video(
    path: Path, frames: int = 40, fps: float = 30.0, size: tuple[int, int] = (320, 240)
) -> None:
    w = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*"MJPG"), fps, size)
    rng = np.random.default_rng(0)
    for _ in range(frames):
        w.write(rng.integers(0, 255, (size[1], size[0], 3), dtype=np.uint8))
    w.release()


@pytest.fixture
def rig(tmp_path):
    """Emulated inclinometer and motor controller on ptys, a video file, a good key."""
    th = EmulatorThread()
    att = (math.radians(2.0), math.radians(-1.0), 0.0)
    imu = InclinometerEmulator(lambda: att, mount=Mount(), rate_hz=100)
    motors = PtyMotorController()
    th.call(imu.start())
    th.call(motors.start())
    video = tmp_path / "drive.avi"
    write_video(video)
    key = tmp_path / "link.key"
    generate_key_file(key)
    cfg = write_config(
        tmp_path,
        f"""[camera]
backend = "file"
device = "{video}"
loop = true
[inclinometer]
port = "{imu.path}"
[motors]
port = "{motors.port}"
[link]
key_file = "{key}"
""",
    )
    yield th, imu, motors, cfg
    th.call(imu.stop())
    th.call(motors.close())
    th.close()


def test_emulated_devices_pass(rig, capsys):
    """The devices answer over real ptys: camera frames, inclinometer readings, ?FID, the key."""
    _th, _imu, motors, cfg = rig
    _code, checks = doctor_json(capsys, "--config", str(cfg))
    for name in (
        "config",
        "camera",
        "camera_frames",
        "inclinometer",
        "motor_controller",
        "key_file",
    ):
        assert checks[name]["ok"], checks[name]
    assert "roll +2.00, pitch -1.00 deg" in checks["inclinometer"]["detail"]
    assert "firmware" in checks["motor_controller"]["detail"]
    assert "320x240" in checks["camera_frames"]["detail"]
    assert "camera frame" in checks["timing_budget"]["detail"]
    # read-only: the controller got one query and nothing that configures or moves it
    assert bytes(motors.received_log) == b"?FID\r"


def test_silent_devices_fail_within_their_timeouts(rig, capsys):
    """A hung inclinometer and a mute controller: failed checks naming protocol and baud."""
    _th, imu, motors, cfg = rig
    imu.silence(True)
    motors.silence(True)
    code, checks = doctor_json(capsys, "--config", str(cfg))
    assert code == 1
    assert not checks["inclinometer"]["ok"] and "baud" in checks["inclinometer"]["fix"]
    assert not checks["motor_controller"]["ok"] and "115200" in checks["motor_controller"]["fix"]


def test_camera_at_the_wrong_size_fails_with_the_fix(rig, tmp_path, capsys):
    """A camera delivering 160x120 when 320x240 is configured: the frames check says so."""
    _th, _imu, _motors, cfg = rig
    small = tmp_path / "small.avi"
    write_video(small, size=(160, 120))
    cfg.write_text(cfg.read_text().replace(str(tmp_path / "drive.avi"), str(small)))
    _code, checks = doctor_json(capsys, "--config", str(cfg))
    assert checks["camera"]["ok"] and not checks["camera_frames"]["ok"]
    assert (
        "160x120" in checks["camera_frames"]["detail"]
        and "width_px" in checks["camera_frames"]["fix"]
    )


def test_systemd_unit_check_reads_exec_start(tmp_path):
    """An installed unit whose ExecStart binary is missing fails; a present one passes."""
    unit = tmp_path / "mas.service"
    unit.write_text("[Service]\nExecStart=/nonexistent/bin/mas run --config /etc/x.toml\n")
    r = mas_doctor.check_unit([str(tmp_path)])
    assert not r.ok and "/nonexistent/bin/mas" in r.detail and "ExecStart" in r.fix
    exe = tmp_path / "mas"
    exe.write_text("#!/bin/sh\n")
    exe.chmod(0o755)
    unit.write_text(f"[Service]\nExecStart={exe} run\n")
    (tmp_path / "multi-user.target.wants").mkdir()
    os.symlink(unit, tmp_path / "multi-user.target.wants" / "mas.service")
    r = mas_doctor.check_unit([str(tmp_path)])
    assert r.ok and "enabled" in r.detail


def test_timing_measurement_runs_the_real_cycle():
    """measure_cycle times MasCore.sense on a frame and returns ordered percentiles."""
    from mas.commands.doctor_devices import _rendered_frame

    cfg = MasConfig()
    p50, p99 = measure_cycle(cfg, _rendered_frame(cfg), cycles=5)
    assert 0 < p50 <= p99


def test_a_port_without_permission_names_the_group(tmp_path, monkeypatch):
    """A serial node the user may not open: the dialout fix (root opens all, so access is faked)."""
    from mas.commands.doctor_devices import device_node_problem

    master, slave = os.openpty()
    assert device_node_problem(os.ttyname(slave), "dialout", "inclinometer", "plug it in") is None
    monkeypatch.setattr(os, "access", lambda path, mode: False)
    r = device_node_problem(os.ttyname(slave), "dialout", "inclinometer", "plug it in")
    os.close(master)
    os.close(slave)
    assert r is not None and not r.ok and "dialout" in r.fix and "not read-write" in r.detail
    not_a_node = device_node_problem(str(tmp_path), "dialout", "x", "plug it in")
    assert not_a_node is not None and not_a_node.detail.endswith("not a device node")


def test_a_port_held_by_another_process_is_not_probed(rig, capsys):
    """A port another program holds fails with the fuser hint; one the running MAS holds is
    left alone (not probed) and passes."""
    import subprocess

    _th, _imu, motors, cfg = rig
    with open(motors.pty_path, "rb") as held:
        other = subprocess.Popen(["sleep", "30"], stdin=held)
        try:
            _code, checks = doctor_json(capsys, "--config", str(cfg))
        finally:
            other.kill()
            other.wait()
    assert not checks["motor_controller"]["ok"] and "fuser" in checks["motor_controller"]["fix"]
    with open(motors.pty_path, "rb") as held:
        mas = subprocess.Popen(["bash", "-c", "exec -a mas sleep 30"], stdin=held)
        try:
            deadline = time.monotonic() + 10
            cmdline = Path(f"/proc/{mas.pid}/cmdline")
            while not cmdline.read_bytes().startswith(b"mas\0") and time.monotonic() < deadline:
                time.sleep(0.01)  # until bash has exec'd into "mas"
            _code, checks = doctor_json(capsys, "--config", str(cfg))
        finally:
            mas.kill()
            mas.wait()
    assert checks["motor_controller"]["ok"] and "not probed" in checks["motor_controller"]["detail"]
    assert bytes(motors.received_log) == b""  # neither run sent the controller anything
