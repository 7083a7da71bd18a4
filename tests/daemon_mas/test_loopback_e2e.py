"""``mas run --sim`` as a child process, driven by a scripted operator station over 127.0.0.1
(the real link, the real handshake). Bounds are generous: the machine is shared."""

from __future__ import annotations

import asyncio
import json
import math
import socket
from pathlib import Path

import pytest

from mas.daemon.probe import ScriptedStation, spawn_mas
from protocol.keys import load_key
from protocol.messages import FaultFlag, SupervisorMode

pytestmark = pytest.mark.e2e

REPORT_FIELDS = (
    "scenario",
    "supervisor",
    "duration_s",
    "cycles",
    "turnover",
    "turnover_t_s",
    "turnover_kind",
    "min_margin",
    "restricted_s",
    "distance_m",
    "final_pose",
    "end_reason",
    "commands_accepted",
    "packets_rejected",
    "watchdog_trips",
    "watchdog_latency_ms_max",
    "watchdog_latency_ms_p50",
    "watchdog_latency_ms_p99",
    "watchdog_latency_ms",
    "ta_ms_p99",
    "lateness_ms_p99",
    "deadline_misses",
    "envelope_interventions",
    "envelope_active_s",
)


def events(log_path: Path) -> list[str]:
    out = []
    for line in log_path.read_text().splitlines():
        try:
            out.append(json.loads(line)["event"])
        except (ValueError, KeyError):
            continue
    return out


async def test_drive_watchdog_stop_and_sigterm(
    tmp_path: Path, flat_scenario: Path, key_file: Path
) -> None:
    """Handshake and packets at T_s; no motion before a neutral re-enable; motion on commands;
    a latched watchdog stop when commands stop; SIGTERM stops the motors first and writes a
    report with every field."""
    report = tmp_path / "report.json"
    log_path = tmp_path / "mas.log"
    with log_path.open("wb") as err:
        mas = await spawn_mas(
            [
                "--sim",
                str(flat_scenario),
                "--listen",
                "127.0.0.1:0",
                "--key",
                str(key_file),
                "--report",
                str(report),
                "--log-format",
                "json",
            ],
            stderr=err.fileno(),
        )
        assert mas.address[0] == "127.0.0.1" and mas.address[1] > 0
        st = ScriptedStation(load_key(key_file), mas.address)
        try:
            await st.start()
            await st.wait_for(lambda: st.established, 10, "handshake")
            n0 = len(st.received)
            await asyncio.sleep(1.0)
            assert 5 <= len(st.received) - n0 <= 16  # terrain packets at T_s = 0.1 s

            st.set(0.5)  # pushed stick, never re-enabled: nothing moves
            await asyncio.sleep(0.8)
            assert st.latest is not None and st.latest.faults & FaultFlag.NOT_ENABLED
            assert all(r.telemetry.v_mps == 0.0 for r in st.received)

            st.set(0.0, reenable=True)
            await st.wait_for(
                lambda: st.latest is not None and not st.latest.faults & FaultFlag.NOT_ENABLED,
                3,
                "re-enabled",
            )
            st.set(0.5)
            await st.wait_for(lambda: st.latest is not None and st.latest.v_mps > 0.4, 5, "moving")

            st.pause()  # the operator station stops commanding (the link stays up)
            await st.wait_for(
                lambda: (
                    st.latest is not None
                    and bool(st.latest.faults & FaultFlag.WATCHDOG_STOP_LATCHED)
                    and st.latest.v_mps == 0.0
                ),
                5,
                "watchdog stop",
            )
            st.pause(False)  # commands again, without a re-enable: it stays stopped
            await asyncio.sleep(0.6)
            assert st.latest is not None and st.latest.v_mps == 0.0
            assert st.latest.faults & FaultFlag.WATCHDOG_STOP_LATCHED
        except (AssertionError, TimeoutError):
            print("\n".join(log_path.read_text().splitlines()[-30:]))  # the MAS's side of it
            raise
        finally:
            await st.close()
            code = await mas.terminate()
    assert code == 0
    r = json.loads(report.read_text())
    missing = [k for k in REPORT_FIELDS if k not in r]
    assert not missing, missing
    assert r["end_reason"] == "interrupted" and r["supervisor"] == "full"
    assert r["turnover"] is False and r["distance_m"] > 0.1
    assert r["watchdog_trips"] == 1 and len(r["watchdog_latency_ms"]) == 1
    # T_wd (250 ms) + one motor period (20 ms) + slack for a shared machine
    assert 250.0 <= r["watchdog_latency_ms"][0] <= 250.0 + 20.0 + 300.0
    assert r["commands_accepted"] > 20 and r["cycles"] > 30
    assert r["ta_ms_p99"] is not None and r["lateness_ms_p99"] is not None
    ev = events(log_path)
    assert ev.index("motors at zero") < ev.index("report written")
    assert ev.index("MAS stopping") < ev.index("motors at zero")


async def test_systemd_notify_protocol(tmp_path: Path, flat_scenario: Path, key_file: Path) -> None:
    """Against a fake NOTIFY_SOCKET: READY=1 once listening, WATCHDOG=1 pings, STATUS= lines,
    STOPPING=1 on SIGTERM."""
    sock_path = tmp_path / "notify.sock"
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    sock.bind(str(sock_path))
    sock.setblocking(False)
    messages: list[str] = []
    loop = asyncio.get_running_loop()
    loop.add_reader(sock.fileno(), lambda: messages.append(sock.recv(4096).decode()))
    try:
        mas = await spawn_mas(
            ["--sim", str(flat_scenario), "--listen", "127.0.0.1:0", "--key", str(key_file)],
            env={"NOTIFY_SOCKET": str(sock_path), "WATCHDOG_USEC": "200000"},
            stderr=asyncio.subprocess.DEVNULL,
        )
        await asyncio.sleep(1.0)
        assert await mas.terminate() == 0
        await asyncio.sleep(0.05)
    finally:
        loop.remove_reader(sock.fileno())
        sock.close()
    assert messages[0].startswith("READY=1")
    assert "listening on 127.0.0.1:" in messages[0]
    pings = [m for m in messages if m == "WATCHDOG=1"]
    assert len(pings) >= 3  # every 0.1 s while healthy
    assert any(m.startswith("STATUS=link ") for m in messages)
    stop_at = next(i for i, m in enumerate(messages) if m.startswith("STOPPING=1"))
    assert stop_at > messages.index(pings[0])


async def test_a_turnover_ends_the_run(key_file: Path, tmp_path: Path) -> None:
    """Driven unsupervised (and --unsafe) down the steep descent and braking on it, the robot
    pitches over: the MAS stops the motors, writes the report and exits 0 by itself."""
    report = tmp_path / "tip.json"
    scenario = Path(__file__).resolve().parents[2] / "sim" / "scenarios" / "steep-descent.toml"
    mas = await spawn_mas(
        [
            "--sim",
            str(scenario),
            "--listen",
            "127.0.0.1:0",
            "--key",
            str(key_file),
            "--report",
            str(report),
            "--unsafe",
            "--log-level",
            "error",
        ],
        stderr=asyncio.subprocess.DEVNULL,
    )
    st = ScriptedStation(load_key(key_file), mas.address, supervisor=SupervisorMode.NONE)
    try:
        await st.start()
        await st.wait_for(lambda: st.established, 10, "handshake")
        st.set(0.0, reenable=True)
        await st.wait_for(
            lambda: st.latest is not None and not st.latest.faults & FaultFlag.NOT_ENABLED,
            3,
            "re-enabled",
        )
        st.set(0.86)
        await st.wait_for(  # well onto the 21 degree descent (positive pitch = nose down)
            lambda: st.latest is not None and st.latest.pitch_rad > math.radians(15), 15, "ramp"
        )
        st.set(0.0)  # brake at a_c downhill, as `none` would
        code = await asyncio.wait_for(mas.proc.wait(), 15)
    finally:
        await st.close()
        await mas.terminate()
    assert code == 0
    r = json.loads(report.read_text())
    assert r["turnover"] is True and r["turnover_kind"] == "pitch_forward"
    assert r["end_reason"] == "turnover" and r["supervisor"] == "none"
