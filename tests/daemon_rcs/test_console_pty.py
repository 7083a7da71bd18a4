"""rcs console on a real pseudo-terminal against the fake MAS child: keys drive, q quits."""

import json
import os
import pty
import re
import select
import signal
import subprocess
import sys
import termios
import time
from pathlib import Path

from protocol.keys import generate_key_file

ROOT = Path(__file__).resolve().parents[2]
ENV = {**os.environ, "PYTHONPATH": str(ROOT), "TERM": "xterm", "COLUMNS": "160", "LINES": "50"}


def test_console_drives_with_the_keyboard_and_restores_the_terminal(tmp_path):
    """Arrow keys drive the robot, the display shows the link and the command, q quits (exit
    0) with a zero command, and the terminal's mode is as it was."""
    key = generate_key_file(tmp_path / "k.key")
    report = tmp_path / "mas.json"
    fake = [sys.executable, "-m", "tests.daemon_rcs.fake_mas", "run", "--sim", "x"]
    mas = subprocess.Popen(
        [*fake, "--listen", "127.0.0.1:0", "--key", str(key), "--report", str(report)],
        cwd=ROOT,
        env=ENV,
        stdout=subprocess.PIPE,
    )
    master, slave = pty.openpty()
    before = termios.tcgetattr(slave)
    out = b""

    def pump(seconds: float) -> None:
        nonlocal out
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            if select.select([master], [], [], 0.05)[0]:
                try:
                    out += os.read(master, 65536)
                except OSError:
                    return

    con = None
    try:
        assert mas.stdout is not None
        port = mas.stdout.readline().decode().strip().rsplit(":", 1)[1]
        console = [sys.executable, "-m", "rcs.cli", "console", "--peer", f"127.0.0.1:{port}"]
        con = subprocess.Popen(
            [*console, "--key", str(key), "--log-file", str(tmp_path / "console.log")],
            cwd=ROOT,
            env=ENV,
            stdin=slave,
            stdout=slave,
            stderr=slave,
            start_new_session=True,
        )
        pump(4.0)
        for _ in range(4):
            os.write(master, b"\x1b[A")  # up: 40 % forward
            pump(0.1)
        pump(1.5)
        os.write(master, b"q")
        pump(1.0)
        assert con.wait(10) == 0
        assert termios.tcgetattr(slave) == before
    finally:
        if con is not None and con.poll() is None:
            con.kill()
        mas.send_signal(signal.SIGTERM)
        mas.wait(10)
        os.close(master)
        os.close(slave)
    r = json.loads(report.read_text())
    assert r["distance_m"] > 0.1 and r["supervisor"] == "full"
    text = re.sub(r"\x1b\[[0-9;?]*[A-Za-z]", "", out.decode(errors="replace"))
    assert "established" in text and "keyboard: deadman held, armed" in text
    assert "v  cmd +0.34" in text
