"""The MAS recording: mas/cycle every cycle, mas/line per new frame, mas/imu at the
inclinometer's rate, readable while and after the daemon runs."""

from __future__ import annotations

import asyncio
from pathlib import Path

import pytest

from common.recorder import read_records
from tests.daemon_mas.conftest import running_daemon

pytestmark = pytest.mark.e2e


async def test_recording_channels(tmp_path: Path, flat_scenario: Path, key_file: Path) -> None:
    """Every channel is there with the documented fields; imu samples outnumber cycles."""
    path = tmp_path / "mas.mcap"
    async with running_daemon(flat_scenario, key_file, record=path) as d:
        await asyncio.sleep(1.2)
        cycles = d.core.stats.cycles if d.core is not None else 0
    recs = list(read_records(path))
    cyc = [m for c, _, m in recs if c == "mas/cycle"]
    line = [m for c, _, m in recs if c == "mas/line"]
    imu = [m for c, _, m in recs if c == "mas/imu"]
    assert len(cyc) >= cycles - 1 >= 8
    first = cyc[-1]
    for key in (
        "cycle",
        "t_s",
        "frame_t_s",
        "ta_ms",
        "lateness_ms",
        "v_mps",
        "omega_rad_s",
        "imu_roll_rad",
        "imu_pitch_rad",
        "imu_t_s",
        "faults",
        "prediction",
        "command",
        "motor",
        "envelope",
        "truth",
    ):
        assert key in first, key
    assert set(first["prediction"]) >= {
        "status",
        "unknown_distance_m",
        "sensed_distance_m",
        "known_behind_m",
        "samples",
    }
    assert first["frame_t_s"] <= first["t_s"]
    assert line and len(line[-1]["rows"]) == 320
    assert any(r is not None for r in line[-1]["rows"])  # the laser line on flat ground
    assert len(imu) > len(cyc)  # ~100 Hz against 10 Hz
    ts = [m["t_s"] for m in imu]
    assert ts == sorted(ts)
