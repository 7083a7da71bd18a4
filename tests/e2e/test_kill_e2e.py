"""Killing either daemon outright (kill -9), end to end."""

import signal
import time

import pytest

from common.recorder import read_records
from tests.e2e.procs import DATA, truth_speeds, wait_for

pytestmark = pytest.mark.e2e

WATCHDOG_S = 0.25  # [watchdog] command_timeout_s
T_S = 0.1


def test_kill_9_of_the_rcs_stops_the_robot_within_the_watchdog_time(procs, key, tmp_path):
    """The RCS vanishes mid-drive: the MAS's watchdog starts the stop within its timeout (plus
    a generous slack), latches it, and the robot comes to rest. The RCS's recording survives
    the kill."""
    mas = procs.mas(DATA / "flat-long.toml", key, record=True)
    assert mas.port is not None
    rec = tmp_path / "rcs.mcap"
    rcs = procs.rcs_run(DATA / "flat-long.toml", mas.port, key, extra=["--record", str(rec)])
    rcs.wait_started()
    time.sleep(2.0)  # at speed
    killed_at = time.monotonic()
    rcs.kill9()
    time.sleep(1.5)
    mas.stop(signal.SIGTERM)
    r = mas.report_json()
    assert r["watchdog_trips"] == 1
    assert r["watchdog_latency_ms_max"] <= 1e3 * (WATCHDOG_S + 2 * T_S + 0.5)
    (stop,) = r["stop_distances"]
    assert stop["v_mps"] > 0.3 and 0.0 < stop["distance_m"] < 0.6
    speeds = truth_speeds(mas.cycles())
    moving_before = [v for t, v in speeds if killed_at - 0.5 < t < killed_at]
    assert min(moving_before) > 0.3
    after = [v for t, v in speeds if t > killed_at + WATCHDOG_S + 0.5 + 0.6]  # + braking time
    assert after and max(after) < 0.005
    cycles = [m for _, _, m in read_records(rec, channel="rcs/cycle")]
    assert len(cycles) >= 15 and cycles[-1]["decision"] is not None


def test_kill_9_of_the_mas_alarms_and_a_restarted_mas_does_not_move(procs, key):
    """The MAS vanishes: the RCS raises the link-loss alarm. A new MAS on the same port is
    reached again, but the scripted operator keeps pushing, so nothing re-enables it."""
    mas = procs.mas(DATA / "flat-long.toml", key)
    port = mas.port
    assert port is not None
    rcs = procs.rcs_run(DATA / "flat-long.toml", port, key)
    rcs.wait_started()
    time.sleep(1.5)
    mas.kill9()
    assert wait_for(lambda: _alarm(rcs, "link_lost"), 5.0)
    mas2 = procs.mas(DATA / "flat-long.toml", key, listen=f"127.0.0.1:{port}", record=True)
    assert wait_for(lambda: _alarm(rcs, "not_enabled"), 10.0)  # reached, waiting to be enabled
    time.sleep(2.0)  # the operator keeps pushing
    assert rcs.alive()
    rcs.stop(signal.SIGTERM)
    mas2.stop(signal.SIGTERM)
    r2 = mas2.report_json()
    assert r2["commands_accepted"] > 10  # the link works ...
    assert r2["distance_m"] == 0.0  # ... and the robot never moved
    assert max(v for _, v in truth_speeds(mas2.cycles())) < 0.005
    rr = rcs.report_json()
    assert rr["rcs"]["link_losses"] >= 1


def _alarm(p, key: str) -> bool:
    return any(e.get("alarm") == key for e in p.events("alarm"))
