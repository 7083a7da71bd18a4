"""The rcs run / console / demo / plot command lines: clear one-line errors, and the plot and
demo paths against recordings and the fake MAS child."""

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from common.recorder import Recorder
from protocol.keys import generate_key_file
from rcs.cli import main
from rcs.daemon.cycle_record import CHANNEL, META_CHANNEL, cycle_message
from rcs.supervisor import Intent
from tests.daemon_rcs.helpers import MemoryMas, core

ROOT = Path(__file__).resolve().parents[2]
RCS = [sys.executable, "-m", "rcs.cli"]
FAKE_MAS = f"{sys.executable} -m tests.daemon_rcs.fake_mas"

SHORT = """
name = "short-flat"
duration_s = {duration}
seed = 1
[terrain]
size_m = [8.0, 4.0]
resolution_m = 0.02
origin_m = [-1.5, -2.0]
[[operator]]
t_s = 0.0
v_mps = 0.5
omega_dps = 0.0
"""


@pytest.fixture
def key(tmp_path: Path) -> Path:
    return generate_key_file(tmp_path / "link.key")


def scenario(tmp_path: Path, duration: float = 1.5) -> Path:
    p = tmp_path / "short.toml"
    p.write_text(SHORT.format(duration=duration))
    return p


def one_line_error(capsys: pytest.CaptureFixture[str], argv: list[str]) -> str:
    code = main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2, err
    assert len(err) == 1 and "Traceback" not in err[0]
    return err[0]


def test_supervisor_none_needs_unsafe(capsys, key):
    """`--supervisor none` against a robot is refused with the reason and the fix."""
    line = one_line_error(capsys, ["run", "--supervisor", "none", "--key", str(key)])
    assert "--unsafe" in line and "turn over" in line


def test_missing_key_says_how_to_make_one(capsys, tmp_path):
    """A missing key file names the rcs keygen fix."""
    line = one_line_error(capsys, ["run", "--key", str(tmp_path / "nope.key")])
    assert "rcs keygen" in line


def test_bad_peer(capsys, key):
    """A malformed --peer is a one-line error naming the expected form."""
    line = one_line_error(capsys, ["run", "--peer", "robot", "--key", str(key)])
    assert "HOST:PORT" in line


def test_headless_without_script_or_joystick_refuses(capsys, key, tmp_path):
    """rcs run with no joystick and no --script says what to do instead."""
    cfg = tmp_path / "rcs.toml"
    cfg.write_text('[joystick]\ndevice = "/dev/input/by-id/no-such-joystick"\n')
    line = one_line_error(capsys, ["run", "--config", str(cfg), "--key", str(key)])
    assert "no joystick" in line and "--script" in line


def test_console_with_joystick_input_but_none_present(capsys, key, tmp_path):
    """rcs console --input joystick without a joystick is refused (auto falls back instead)."""
    cfg = tmp_path / "rcs.toml"
    cfg.write_text('[joystick]\ndevice = "/dev/input/by-id/no-such-joystick"\n')
    line = one_line_error(
        capsys, ["console", "--input", "joystick", "--config", str(cfg), "--key", str(key)]
    )
    assert "no-such-joystick" in line


def test_config_error_names_the_key(capsys, tmp_path, key):
    """A bad config value is one line naming the file and key."""
    cfg = tmp_path / "rcs.toml"
    cfg.write_text("[supervisor]\nmode = 'fast'\n")
    line = one_line_error(capsys, ["run", "--config", str(cfg), "--key", str(key)])
    assert "rcs.toml" in line and "mode" in line


def test_demo_missing_scenario(capsys):
    """rcs demo with a missing scenario file is a one-line error."""
    line = one_line_error(capsys, ["demo", "--scenario", "nope.toml", "--headless"])
    assert "nope.toml" in line


def test_plot_from_a_recording(tmp_path, capsys):
    """rcs plot draws the signal panels from an RCS recording and says why there is no path."""
    c = core()
    mas = MemoryMas(c)
    c.set_intent(Intent(0.4, math.radians(20)))
    path = tmp_path / "rcs.mcap"
    with Recorder(path) as rec:
        rec.write(META_CHANNEL, 0, {"scenario": "flat", "supervisor": "full", "d_tr_m": 0.68})
        for i in range(8):
            mas.packet()
            rec.write(CHANNEL, i, cycle_message(c, mas.t, 0.0))
            rec.flush()
    out = tmp_path / "plots"
    assert main(["plot", str(path), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert (out / "signals.png").stat().st_size > 1000
    assert "no path.png" in text and "vehicle truth" in text


def test_plot_missing_log(capsys, tmp_path):
    """rcs plot on a missing file is a one-line error."""
    line = one_line_error(capsys, ["plot", str(tmp_path / "x.mcap"), "--out", str(tmp_path)])
    assert "no such file" in line


# --- rcs demo against the fake MAS child ----------------------------------------------------------


def demo(tmp_path: Path, *extra: str, mas_args: str = "", duration: float = 1.5):
    report = tmp_path / "report.json"
    argv = [
        *RCS,
        "demo",
        "--scenario",
        str(scenario(tmp_path, duration)),
        "--headless",
        "--report",
        str(report),
        "--mas-command",
        f"{FAKE_MAS} {mas_args}".strip(),
        "--log-level",
        "warning",
        *extra,
    ]
    return argv, report


def run_demo(argv: list[str], timeout: float = 60) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run(
        argv, check=False, cwd=ROOT, capture_output=True, text=True, timeout=timeout, env=env
    )


def test_demo_runs_the_scenario_and_reports(tmp_path):
    """A headless demo drives for the scenario's duration and merges both sides' figures."""
    argv, report = demo(tmp_path)
    p = run_demo(argv)
    assert p.returncode == 0, p.stderr
    r = json.loads(report.read_text())
    assert r["end_reason"] == "duration" and r["turnover"] is False
    assert r["distance_m"] > 0.2 and r["fake"] is True  # the child's truth, merged
    assert r["link"]["rtt_ms_p50"] is not None and r["link"]["sent"] > 10
    assert r["restricted_s"] == 0.0 and r["stopped_s"] < 0.5
    assert "no turnover" in p.stdout and "distance" in p.stdout


def test_demo_ends_when_the_mas_ends_its_run(tmp_path):
    """A MAS that ends by itself (a turnover) ends the demo early; the report says turnover."""
    argv, report = demo(tmp_path, mas_args="--turnover-after-s 0.8", duration=10.0)
    t0 = time.monotonic()
    p = run_demo(argv)
    assert p.returncode == 0, p.stderr
    assert time.monotonic() - t0 < 8.0
    r = json.loads(report.read_text())
    assert r["turnover"] is True and r["end_reason"] == "turnover"
    assert "TURNOVER: roll_right" in p.stdout


def test_demo_with_a_dying_mas_reports_the_failure(tmp_path):
    """The MAS crashing mid-run: exit 1, the report has no truth and says why."""
    argv, report = demo(tmp_path, mas_args="--die-after-s 0.8", duration=10.0)
    p = run_demo(argv)
    assert p.returncode == 1, p.stderr
    r = json.loads(report.read_text())
    assert r["turnover"] is None and r["distance_m"] is None
    assert "status 3" in r["error"] and r["end_reason"] == "error"
    assert "ERROR:" in p.stdout and "no turnover" not in p.stdout


def test_demo_ctrl_c_tears_down_without_orphans(tmp_path):
    """Ctrl-C: the MAS child is stopped (no orphan), the report is written, exit 130."""
    pid_file = tmp_path / "mas.pid"
    argv, report = demo(tmp_path, mas_args=f"--pid-file {pid_file}", duration=30.0)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(argv, cwd=ROOT, env=env, stdout=subprocess.PIPE, text=True)
    try:
        end = time.monotonic() + 30
        while not pid_file.exists() and time.monotonic() < end:
            time.sleep(0.05)
        mas_pid = int(pid_file.read_text())
        time.sleep(1.0)
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=30)
    finally:
        proc.kill()
    assert proc.returncode == 130
    assert _dead_soon(mas_pid)
    r = json.loads(report.read_text())
    assert r["end_reason"] == "interrupted" and r["distance_m"] > 0
    assert "interrupted" in out


def test_demo_killed_outright_leaves_no_orphan(tmp_path):
    """kill -9 of rcs demo: the kernel's PDEATHSIG stops the MAS child."""
    pid_file = tmp_path / "mas.pid"
    argv, _ = demo(tmp_path, mas_args=f"--pid-file {pid_file}", duration=30.0)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(argv, cwd=ROOT, env=env, stdout=subprocess.DEVNULL)
    try:
        end = time.monotonic() + 30
        while not pid_file.exists() and time.monotonic() < end:
            time.sleep(0.05)
        mas_pid = int(pid_file.read_text())
        proc.kill()
        proc.wait(10)
    finally:
        proc.kill()
    assert _dead_soon(mas_pid)


def _dead_soon(pid: int, timeout_s: float = 10.0) -> bool:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return True
        try:
            state = Path(f"/proc/{pid}/stat").read_text().split(") ", 1)[1][0]
        except OSError:
            return True
        if state == "Z":
            return True
        time.sleep(0.05)
    return False


def test_demo_ctrl_c_while_the_mas_starts(tmp_path):
    """Ctrl-C before the MAS is ready: the child is stopped, exit 130, the report says so."""
    pid_file = tmp_path / "mas.pid"
    argv, report = demo(tmp_path, mas_args=f"--pid-file {pid_file} --delay-ready-s 20")
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(argv, cwd=ROOT, env=env, stdout=subprocess.PIPE, text=True)
    try:
        end = time.monotonic() + 30
        while not pid_file.exists() and time.monotonic() < end:
            time.sleep(0.05)
        mas_pid = int(pid_file.read_text())
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=30)
    finally:
        proc.kill()
    assert proc.returncode == 130 and "interrupted before the run started" in out
    assert _dead_soon(mas_pid)
    r = json.loads(report.read_text())
    assert r["end_reason"] == "interrupted" and r["turnover"] is None
