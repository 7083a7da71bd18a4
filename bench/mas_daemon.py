"""MAS daemon benchmark: the real ``mas run --sim`` process, driven over 127.0.0.1 by the
scripted station (the real link), in real time.

``run() -> dict`` measures:

- ``watchdog``: ``cutoffs`` command cut-offs (the station stops commanding while the robot drives
  at 0.86 m/s on flat ground; the link stays up). For each: the watchdog latency at the motor
  interface (last accepted command -> first decreasing command written to the RoboteQ port;
  ``latency_ms_p50/p99/max``) and the stop distance on the simulated world's truth (from the
  last accepted command to standstill; ``stop_distance_m_mean/max``), from the MAS report;
- ``timing``: T_a (frame capture -> packet sent) and cycle lateness (wake-up - deadline) p50 /
  p99 / max, deadline misses and the cycle's compute time, while driving, at T_s = 100 ms and
  20 ms (the simulated camera free-runs at max(30 fps, 1/T_s); at 20 ms also at 100 fps).

Real time on a shared 2-core machine: figures vary with the load (``load_avg`` is included).
``python -m bench.mas_daemon [--quick] [--out FILE]`` prints (and writes) the JSON.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import statistics
import tempfile
from pathlib import Path
from typing import Any

from mas.daemon.probe import ScriptedStation, sim_run_args, spawn_mas
from protocol.keys import generate_key_file, load_key
from protocol.messages import FaultFlag

FLAT = """
name = "bench-flat"
duration_s = 600.0
seed = 7

[terrain]
size_m = [90.0, 8.0]
resolution_m = 0.02
origin_m = [-2.0, -4.0]
"""

V_MPS = 0.86


def _config(directory: Path, cycle_period_s: float, fps: float) -> Path:
    p = directory / f"mas-{cycle_period_s}-{fps}.toml"
    p.write_text(f"[link]\ncycle_period_s = {cycle_period_s}\n[camera]\nfps = {fps}\n")
    return p


async def _session(
    directory: Path,
    key: Path,
    cycle_period_s: float,
    fps: float,
    script: Any,
) -> dict[str, Any]:
    scenario = directory / "flat.toml"
    scenario.write_text(FLAT)
    report = directory / f"report-{cycle_period_s}-{fps}.json"
    with (directory / "mas.log").open("ab") as err:
        config = _config(directory, cycle_period_s, fps)
        mas = await spawn_mas(sim_run_args(scenario, key, report, config), stderr=err.fileno())
        st = ScriptedStation(load_key(key), mas.address, cycle_period_s=cycle_period_s)
        try:
            await st.start()
            await st.wait_for(lambda: st.established, 10, "handshake")
            await script(st)
        finally:
            await st.close()
            await mas.terminate(20.0)
    out: dict[str, Any] = json.loads(report.read_text())
    return out


async def _reenable(st: ScriptedStation) -> None:
    st.set(0.0, reenable=True)
    await st.wait_for(
        lambda: (
            st.latest is not None
            and not st.latest.faults & (FaultFlag.NOT_ENABLED | FaultFlag.WATCHDOG_STOP_LATCHED)
        ),
        3,
        "re-enabled",
    )


def _cutoffs(n: int) -> Any:
    async def script(st: ScriptedStation) -> None:
        for _ in range(n):
            await _reenable(st)
            st.set(V_MPS)
            await st.wait_for(
                lambda: st.latest is not None and st.latest.v_mps > V_MPS - 0.01, 5, "full speed"
            )
            await asyncio.sleep(0.3)  # steady
            st.pause()
            await st.wait_for(
                lambda: (
                    st.latest is not None
                    and bool(st.latest.faults & FaultFlag.WATCHDOG_STOP_LATCHED)
                    and st.latest.v_mps == 0.0
                ),
                5,
                "stopped",
            )
            await asyncio.sleep(0.3)  # at rest: the stop distance is complete
            st.set(0.0)
            st.pause(False)

    return script


def _drive(seconds: float) -> Any:
    async def script(st: ScriptedStation) -> None:
        await _reenable(st)
        st.set(0.5, 0.2)  # a gentle arc: both terrain models and the corridor at work
        await asyncio.sleep(seconds)
        st.set(0.0)
        await asyncio.sleep(0.5)

    return script


def _timing(r: dict[str, Any]) -> dict[str, Any]:
    keys = (
        "cycles",
        "ta_ms_p50",
        "ta_ms_p99",
        "ta_ms_max",
        "lateness_ms_p50",
        "lateness_ms_p99",
        "lateness_ms_max",
        "deadline_misses",
        "skipped_cycles",
        "cycle_compute_ms_p50",
        "cycle_compute_ms_p99",
        "timing_budget_broken_cycles",
    )
    out = {k: r.get(k) for k in keys}
    out["rtt_ms_p50"] = r["link"]["rtt_ms_p50"]
    out["rtt_ms_p99"] = r["link"]["rtt_ms_p99"]
    out["frames_reused"] = r["camera"]["frames_reused"]
    return out


async def _watchdog(d: Path, key: Path, n: int) -> dict[str, Any]:
    r = await _session(d, key, 0.1, 30.0, _cutoffs(n))
    lat = r["watchdog_latency_ms"]
    stops = [s["distance_m"] for s in r.get("stop_distances", []) if s["v_mps"] > V_MPS - 0.02]
    return {
        "cutoffs": len(lat),
        "command_timeout_ms": 250.0,
        "motor_period_ms": 20.0,
        "latency_ms_p50": r["watchdog_latency_ms_p50"],
        "latency_ms_p99": r["watchdog_latency_ms_p99"],
        "latency_ms_max": r["watchdog_latency_ms_max"],
        "latency_ms": lat,
        "stop_v_mps": V_MPS,
        "stop_distance_m_mean": round(statistics.fmean(stops), 4) if stops else None,
        "stop_distance_m_max": max(stops) if stops else None,
        "stop_distances_m": stops,
        # 250 ms at v, then braking at a_c = 1.5 m/s^2 (flat: the pitch bound allows a_c)
        "stop_distance_m_ideal": round(V_MPS * 0.25 + V_MPS**2 / (2 * 1.5), 4),
    }


def _machine() -> dict[str, Any]:
    return {"load_avg": [round(x, 2) for x in os.getloadavg()], "cpus": os.cpu_count()}


async def _run(quick: bool, parts: tuple[str, ...], cutoffs: int) -> dict[str, Any]:
    out: dict[str, Any] = {}
    with tempfile.TemporaryDirectory(prefix="bench-mas-") as tmp:
        d = Path(tmp)
        key = generate_key_file(d / "link.key")
        if "watchdog" in parts:
            out["watchdog"] = await _watchdog(d, key, 5 if quick else cutoffs)
        if "timing" in parts:
            seconds = 6.0 if quick else 20.0
            out["timing"] = {
                "ts_100ms": _timing(await _session(d, key, 0.1, 30.0, _drive(seconds))),
                "ts_20ms": _timing(await _session(d, key, 0.02, 30.0, _drive(seconds))),
                "ts_20ms_camera_100fps": _timing(
                    await _session(d, key, 0.02, 100.0, _drive(seconds))
                ),
            }
    out.update(_machine())
    return out


def run(
    quick: bool = False, parts: tuple[str, ...] = ("watchdog", "timing"), cutoffs: int = 25
) -> dict[str, Any]:
    return asyncio.run(_run(quick, parts, cutoffs))


def main(parts: tuple[str, ...] = ("watchdog", "timing"), prog: str = "bench.mas_daemon") -> None:
    ap = argparse.ArgumentParser(prog=f"python -m {prog}", description=__doc__)
    ap.add_argument("--quick", action="store_true", help="5 cut-offs and 6 s drives")
    ap.add_argument("--cutoffs", type=int, default=25, help="command cut-offs (default 25)")
    ap.add_argument("--out", help="also write the JSON here")
    args = ap.parse_args()
    result = run(args.quick, parts, args.cutoffs)
    text = json.dumps(result, indent=2, allow_nan=False)
    print(text)
    if args.out:
        Path(args.out).write_text(text + "\n")


if __name__ == "__main__":
    main()
