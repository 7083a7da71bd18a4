"""Loopback benchmark: the real ``mas run --sim`` and a real RCS process over 127.0.0.1, in real
time, at T_s = 20 ms, for ``cycles`` cycles (2000 or more).

The MAS renders its simulated camera (50 fps), reads the emulated inclinometer and motor
controller on ptys and sends a terrain packet every cycle; the RCS process runs the real
``RcsCore`` (full supervisor), answers every terrain packet with a command at once and streams
commands every T_s/2. The operator script weaves gently along a flat strip at 0.5 m/s. From
the MAS's report:

- ``rtt_ms``: terrain packet sent (the MAS's ``sendto`` returned) -> the first command
  answering it (its ``terrain_cycle``) received by the MAS's ``datagram_received``
  (``response_ms``: the kernel both ways, the RCS's wake-up, verify + decode, supervisor and
  encode, and the MAS loop's wake-up; ``python -m bench.loopback_legs`` splits it into legs);
- ``lateness_ms``: cycle wake-up - deadline (``lateness_ms``);
- ``compute_ms``: cycle wake-up -> packet sent (``cycle_compute_ms``: sensors read, laser line,
  triangulation, both terrain models, the envelope, encode, HMAC and ``sendto``);
- ``link_rtt_ms``: the link's own round trip (echo, minus the peer's hold time);
- ``load_avg``: the 1-minute load average before and after (the machine is shared),
  ``steal_pct``: the share of CPU time the host took from this virtual machine meanwhile, and
  ``cpu_pressure_pct``: the share of the session's wall time during which some runnable task
  waited for a CPU (the kernel's PSI; other engineers' jobs show up here).

``run(cycles, repeats, rt_repeats)`` returns the median over repeats of each figure and every
repeat's figures; ``realtime`` the same for sessions with both daemons' loop threads at
SCHED_FIFO. The RCS is ``rcs run --headless --script`` (the real operator daemon).
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from mas.daemon.probe import sim_run_args, spawn_mas
from protocol.keys import generate_key_file

T_S = 0.02
CAMERA_FPS = 50.0
V_MPS = 0.5
WEAVE_DPS = 10.0
WEAVE_S = 4.0
RT_PRIORITY = 20

SCENARIO = """
name = "bench-loopback"
duration_s = {duration}
seed = 7

[terrain]
size_m = [{length}, 8.0]
resolution_m = 0.02
origin_m = [-2.0, -4.0]

[[terrain.feature]]
kind = "noise"
amplitude_m = 0.004
wavelength_m = 0.3
seed = 3
"""


def _scenario(duration_s: float) -> str:
    text = SCENARIO.format(duration=duration_s, length=round(V_MPS * duration_s + 10.0, 1))
    steps = ["[[operator]]\nt_s = 0.0\nv_mps = 0.0\nomega_dps = 0.0\n"]
    t, sign = 0.5, 1.0
    while t < duration_s:
        steps.append(f"[[operator]]\nt_s = {t}\nv_mps = {V_MPS}\nomega_dps = {sign * WEAVE_DPS}\n")
        t += WEAVE_S if t > 0.5 else WEAVE_S / 2  # half a weave first: stays near the centre
        sign = -sign
    return text + "\n" + "\n".join(steps)


def rcs_command() -> list[str]:
    """The RCS process: the operator daemon driving a scenario's script."""
    return [sys.executable, "-m", "rcs.cli", "run", "--headless"]


def _load_avg() -> float:
    return round(os.getloadavg()[0], 2)


def cpu_times() -> tuple[int, int]:
    """(steal, total) jiffies of all CPUs (/proc/stat): a virtual machine's vCPUs are sometimes
    descheduled by the host (steal), which no priority inside the guest can prevent."""
    try:
        fields = [int(x) for x in Path("/proc/stat").read_text().split("\n", 1)[0].split()[1:]]
    except (OSError, ValueError):
        return 0, 0
    return (fields[7] if len(fields) > 7 else 0), sum(fields[:8])


def steal_pct(before: tuple[int, int], after: tuple[int, int]) -> float | None:
    total = after[1] - before[1]
    return round(100.0 * (after[0] - before[0]) / total, 2) if total > 0 else None


def cpu_pressure_us() -> int | None:
    """The kernel's CPU pressure stall total (/proc/pressure/cpu, "some": microseconds during
    which at least one runnable task waited for a CPU), or None without PSI."""
    try:
        first = Path("/proc/pressure/cpu").read_text().split("\n", 1)[0]
        return int(first.rsplit("total=", 1)[1])
    except (OSError, ValueError, IndexError):
        return None


def pressure_pct(before: int | None, after: int | None, wall_s: float) -> float | None:
    if before is None or after is None or wall_s <= 0:
        return None
    return round(100.0 * (after - before) / (wall_s * 1e6), 1)


def _realtime(pid: int, priority: int) -> None:
    """SCHED_FIFO for a process's main thread (its event loop), as a robot's unit would set
    (systemd CPUSchedulingPolicy=fifo): what remains is the daemons' own latency."""
    os.sched_setscheduler(pid, os.SCHED_FIFO, os.sched_param(priority))


async def run_session(
    d: Path,
    key: Path,
    cycles: int,
    k: int,
    rt_priority: int = 0,
    *,
    busy_poll_s: float | None = None,
) -> dict[str, Any]:
    """One MAS + RCS session of ``cycles`` cycles in ``d`` (``busy_poll_s``: both daemons'
    ``[link] busy_poll_s``, None = their default); its figures, as in the module doc."""
    duration = round(cycles * T_S + 1.0, 2)
    scenario = d / "loopback.toml"
    scenario.write_text(_scenario(duration))
    link = f"[link]\ncycle_period_s = {T_S}\n"
    if busy_poll_s is not None:  # else the daemons' default
        link += f"busy_poll_s = {busy_poll_s}\n"
    mas_cfg = d / "mas.toml"
    mas_cfg.write_text(f"{link}[camera]\nfps = {CAMERA_FPS}\n")
    report = d / f"mas-report-{k}.json"
    load_before = _load_avg()
    cpu_before = cpu_times()
    psi_before, wall_before = cpu_pressure_us(), time.monotonic()
    with (d / "mas.log").open("ab") as err:
        mas = await spawn_mas(sim_run_args(scenario, key, report, mas_cfg), stderr=err.fileno())
        host, port = mas.address
        if rt_priority:
            _realtime(mas.proc.pid, rt_priority)
        rcs_cfg = d / "rcs.toml"
        rcs_cfg.write_text(f'{link}peer = "{host}:{port}"\n')
        try:
            rcs = await asyncio.create_subprocess_exec(
                *rcs_command(),
                "--config",
                str(rcs_cfg),
                "--peer",
                f"{host}:{port}",
                "--key",
                str(key),
                "--script",
                str(scenario),
                "--duration-s",
                str(duration),
                "--report",
                str(d / f"rcs-report-{k}.json"),
                stdout=asyncio.subprocess.DEVNULL,
                stderr=err.fileno(),
            )
            if rt_priority:
                _realtime(rcs.pid, rt_priority)
            code = await asyncio.wait_for(rcs.wait(), duration + 60.0)
        finally:
            with contextlib.suppress(ProcessLookupError):
                if "rcs" in locals() and rcs.returncode is None:
                    rcs.kill()
            await mas.terminate(20.0)
    if code != 0:
        tail = (d / "mas.log").read_text().splitlines()[-5:]
        raise RuntimeError(f"the RCS process exited {code}: {tail}")
    r: dict[str, Any] = json.loads(report.read_text())
    rcs_rep = d / f"rcs-report-{k}.json"
    station = json.loads(rcs_rep.read_text()) if rcs_rep.exists() else {}
    rcs_link = station.get("link", {})
    return {
        "cycles": r["cycles"],
        "rtt_ms_p50": r["response_ms_p50"],
        "rtt_ms_p99": r["response_ms_p99"],
        "rtt_ms_max": r["response_ms_max"],
        "responses": r["responses"],
        "lateness_ms_p50": r["lateness_ms_p50"],
        "lateness_ms_p99": r["lateness_ms_p99"],
        "lateness_ms_max": r["lateness_ms_max"],
        "compute_ms_p50": r["cycle_compute_ms_p50"],
        "compute_ms_p99": r["cycle_compute_ms_p99"],
        "compute_ms_max": r["cycle_compute_ms_max"],
        "link_rtt_ms_p50": r["link"]["rtt_ms_p50"],
        "link_rtt_ms_p99": r["link"]["rtt_ms_p99"],
        "ta_ms_p99": r["ta_ms_p99"],
        "deadline_misses": r["deadline_misses"],
        "loop_stalls": r["loop_stalls"],
        # a stall latches a local fault and the robot stops: a standing robot's cycle is not
        # a driving one's (the terrain model fills its blind zone every cycle), so say which
        "local_faults": [
            f"{f.get('t_s')} s {f.get('cause')}: {f.get('reason')}"
            for f in (r.get("local_faults") or [])
        ][:10],
        "distance_m": r.get("distance_m"),
        "rcs_link_rtt_ms_p50": rcs_link.get("rtt_ms_p50"),
        "rcs_link_rtt_ms_p99": rcs_link.get("rtt_ms_p99"),
        "rcs_restricted_s": station.get("restricted_s"),
        # what polling for the datagrams caught and cost (None: off)
        "mas_busy_poll": r.get("udp", {}).get("busy_poll"),
        "rcs_busy_poll": station.get("rcs", {}).get("busy_poll"),
        "rt_priority": rt_priority,
        "load_avg_before": load_before,
        "load_avg_after": _load_avg(),
        "steal_pct": steal_pct(cpu_before, cpu_times()),
        "cpu_pressure_pct": pressure_pct(
            psi_before, cpu_pressure_us(), time.monotonic() - wall_before
        ),
    }


FIGURES = ("rtt_ms_p50", "rtt_ms_p99", "lateness_ms_p99", "compute_ms_p50", "compute_ms_p99")


def _medians(runs: list[dict[str, Any]]) -> dict[str, Any]:
    return {f: statistics.median(r[f] for r in runs if r[f] is not None) for f in FIGURES}


async def _run(cycles: int, repeats: int, rt_repeats: int, off_repeats: int) -> dict[str, Any]:
    runs: list[dict[str, Any]] = []
    rt_runs: list[dict[str, Any]] = []
    off_runs: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory(prefix="bench-loopback-") as tmp:
        d = Path(tmp)
        key = generate_key_file(d / "link.key")
        for k in range(max(repeats, rt_repeats, off_repeats)):  # interleaved: load hits all alike
            if k < repeats:
                runs.append(await run_session(d, key, cycles, k))
            if k < rt_repeats:
                rt_runs.append(await run_session(d, key, cycles, 100 + k, RT_PRIORITY))
            if k < off_repeats:
                off_runs.append(await run_session(d, key, cycles, 200 + k, busy_poll_s=0.0))
    out: dict[str, Any] = _medians(runs)
    out.update(
        cycle_period_ms=T_S * 1e3,
        camera_fps=CAMERA_FPS,
        cycles=sum(r["cycles"] for r in runs),
        rcs=" ".join(rcs_command()[2:]),
        runs=runs,
    )
    if rt_runs:
        out["realtime"] = {**_medians(rt_runs), "rt_priority": RT_PRIORITY, "runs": rt_runs}
    if off_runs:
        out["busy_poll_off"] = {**_medians(off_runs), "runs": off_runs}
    return out


def run(
    cycles: int = 2200, repeats: int = 3, rt_repeats: int = 0, off_repeats: int = 0
) -> dict[str, Any]:
    """``rt_repeats`` more sessions with both daemons' loop threads at SCHED_FIFO (skipped
    where the system refuses it): how much of the tail is the shared machine's load.
    ``off_repeats`` more with busy polling off (``[link] busy_poll_s = 0``): what it buys."""
    if rt_repeats and not _can_realtime():
        rt_repeats = 0
    return asyncio.run(_run(cycles, repeats, rt_repeats, off_repeats))


def _can_realtime() -> bool:
    try:
        _realtime(0, RT_PRIORITY)
    except (OSError, AttributeError):
        return False
    os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    return True


if __name__ == "__main__":
    ap = argparse.ArgumentParser(prog="python -m bench.loopback", description=__doc__)
    ap.add_argument("--cycles", type=int, default=2200)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--rt-repeats", type=int, default=0, help="sessions at SCHED_FIFO")
    ap.add_argument("--off-repeats", type=int, default=0, help="sessions without busy polling")
    a = ap.parse_args()
    print(json.dumps(run(a.cycles, a.repeats, a.rt_repeats, a.off_repeats), indent=1))
