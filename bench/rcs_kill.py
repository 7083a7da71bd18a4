"""The MAS watchdog when the operator station dies: ``kill -9`` of a real ``rcs run`` process.

``python -m bench.rcs_kill [--runs N] [--out FILE]``: one real ``mas run --sim`` on flat ground
(a new one every 5 runs, so the robot stays on the map); per run a real ``rcs run --headless
--script`` drives straight at 0.86 m/s (a neutral step first re-enables the latched robot), is
killed with SIGKILL at speed, and the robot is left to stop. From the MAS reports: the watchdog
latency at the motor interface (last accepted command -> first decreasing command written to
the RoboteQ port) and the stop distance on the simulated truth (last accepted command ->
standstill). This is the real-process counterpart of bench.watchdog_latency (which cuts the
command stream of a scripted station instead).

Real time on a shared machine: ``load_avg`` is included with the figures.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import select
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from mas.daemon.probe import sim_run_args

ROOT = Path(__file__).resolve().parents[1]
PY = sys.executable
ENV = {**os.environ, "PYTHONPATH": str(ROOT), "PYTHONUNBUFFERED": "1"}
RUNS_PER_MAS = 5

FLAT = """
name = "bench-rcs-kill"
duration_s = 600.0
seed = 8

[terrain]
size_m = [60.0, 8.0]
resolution_m = 0.04
origin_m = [-2.0, -4.0]

[[operator]]  # neutral with the deadman held: re-enables a robot its watchdog latched
t_s = 0.0
v_mps = 0.0
omega_dps = 0.0

[[operator]]
t_s = 0.4
v_mps = 0.86
omega_dps = 0.0
"""


def _start(argv: list[str], log: Path, stdout: Any = subprocess.DEVNULL) -> subprocess.Popen[bytes]:
    with log.open("ab") as err:
        return subprocess.Popen(
            argv,
            cwd=ROOT,
            env=ENV,
            stdin=subprocess.DEVNULL,
            stdout=stdout,
            stderr=err,
            start_new_session=True,
        )


def _ready_port(p: subprocess.Popen[bytes], timeout_s: float = 60.0) -> int:
    assert p.stdout is not None
    end, buf = time.monotonic() + timeout_s, b""
    while time.monotonic() < end and p.poll() is None:
        if select.select([p.stdout], [], [], 0.2)[0]:
            buf += os.read(p.stdout.fileno(), 4096)
            for line in buf.decode(errors="replace").splitlines():
                if line.startswith("MAS_LISTENING "):
                    return int(line.rsplit(":", 1)[1])
    raise RuntimeError(f"mas run --sim not ready (exit {p.poll()})")


def _started(log: Path) -> bool:
    return b'"run_started"' in log.read_bytes() if log.exists() else False


def _pct(values: list[float], p: float) -> float:
    ordered = sorted(values)
    return ordered[max(0, math.ceil(p / 100 * len(ordered)) - 1)]


def _one_mas(
    d: Path, key: Path, scenario: Path, runs: int, idx: int, *, supervisor: str
) -> dict[str, Any]:
    report = d / f"mas-report-{idx}.json"
    mas = _start(
        [PY, "-m", "mas.cli", "run", *sim_run_args(scenario, key, report)],
        d / "mas.log",
        stdout=subprocess.PIPE,
    )
    try:
        port = _ready_port(mas)
        for i in range(runs):
            log = d / f"rcs-{idx}-{i}.log"
            rcs = _start(
                [
                    PY,
                    "-m",
                    "rcs.cli",
                    "run",
                    "--headless",
                    "--script",
                    str(scenario),
                    "--peer",
                    f"127.0.0.1:{port}",
                    "--key",
                    str(key),
                    "--log-format",
                    "json",
                    "--supervisor",
                    supervisor,
                    "--unsafe",  # allowed for `none`: the peer is our own simulator
                ],
                log,
            )
            end = time.monotonic() + 60
            while not _started(log) and time.monotonic() < end and rcs.poll() is None:
                time.sleep(0.05)
            time.sleep(0.4 + 0.6 + 1.0)  # neutral, ramp to 0.86 m/s, cruise
            rcs.kill()  # SIGKILL: no goodbye, no zero command
            rcs.wait(10)
            time.sleep(1.5)  # watchdog + braking
        mas.send_signal(signal.SIGTERM)
        mas.wait(30)
    finally:
        if mas.poll() is None:
            os.killpg(mas.pid, signal.SIGKILL)
            mas.wait(10)
        if mas.stdout is not None:
            mas.stdout.close()
    data: dict[str, Any] = json.loads(report.read_text())
    return data


def run(runs: int = 20, supervisor: str = "none") -> dict[str, Any]:
    """``none`` by default: on flat ground it drives at the full 0.86 m/s the stop distance is
    quoted at (the `full` supervisor is not the subject here, the MAS watchdog is)."""
    from protocol.keys import generate_key_file

    latencies: list[float] = []
    stops: list[dict[str, float]] = []
    trips = 0
    with tempfile.TemporaryDirectory(prefix="bench-rcs-kill-") as tmp:
        d = Path(tmp)
        key = generate_key_file(d / "link.key")
        scenario = d / "flat.toml"
        scenario.write_text(FLAT)
        done, idx = 0, 0
        while done < runs:
            n = min(RUNS_PER_MAS, runs - done)
            r = _one_mas(d, key, scenario, n, idx, supervisor=supervisor)
            latencies += [float(v) for v in r.get("watchdog_latency_ms", [])]
            stops += r.get("stop_distances", [])
            trips += int(r.get("watchdog_trips", 0))
            done += n
            idx += 1
    dist = [float(s["distance_m"]) for s in stops]
    v0 = [float(s["v_mps"]) for s in stops]
    return {
        "runs": runs,
        "supervisor": supervisor,
        "watchdog_trips": trips,
        "latency_ms_p50": round(statistics.median(latencies), 2) if latencies else None,
        "latency_ms_p99": round(_pct(latencies, 99), 2) if latencies else None,
        "latency_ms_max": round(max(latencies), 2) if latencies else None,
        "stop_distance_m_mean": round(statistics.fmean(dist), 3) if dist else None,
        "stop_distance_m_max": round(max(dist), 3) if dist else None,
        "stop_v_mps_mean": round(statistics.fmean(v0), 3) if v0 else None,
        "stop_v_mps_min": round(min(v0), 3) if v0 else None,
        "stops": len(stops),
        "load_avg": [round(x, 2) for x in os.getloadavg()],
    }


def main() -> None:
    ap = argparse.ArgumentParser(prog="python -m bench.rcs_kill", description=__doc__)
    ap.add_argument("--runs", type=int, default=20, help="kill -9 runs (default 20)")
    ap.add_argument("--supervisor", default="none", help="the RCS's mode (default none)")
    ap.add_argument("--out", help="also write the JSON here")
    args = ap.parse_args()
    result = run(args.runs, args.supervisor)
    text = json.dumps(result, indent=2, allow_nan=False)
    print(text)
    if args.out:
        Path(args.out).write_text(text + "\n")


if __name__ == "__main__":
    main()
