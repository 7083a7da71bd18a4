"""The ground-truth driver and its report and record (DESIGN.md §6 fields)."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from sim.drive import drive
from sim.record import COLUMNS, RunRecord
from sim.scenario import load_scenario

RAMP = """
name = "ramp"
duration_s = 6.0
seed = 1
[terrain]
size_m = [9.0, 4.0]
resolution_m = 0.02
origin_m = [-1.0, -2.0]
[[terrain.feature]]
kind = "ramp"
start_m = [1.5, 0.0]
length_m = 5.0
slope_deg = 8.0
[[operator]]
t_s = 0.0
v_mps = 0.6
omega_dps = 0.0
"""

DESCENT_BRAKE = """
name = "descent-brake"
duration_s = 8.0
[terrain]
size_m = [10.0, 4.0]
resolution_m = 0.02
origin_m = [-1.0, -2.0]
[[terrain.feature]]
kind = "ramp"
start_m = [2.0, 0.0]
length_m = 6.0
slope_deg = -22.0
[[operator]]
t_s = 0.0
v_mps = 0.6
omega_dps = 0.0
[[operator]]
t_s = 5.0
v_mps = 0.0
omega_dps = 0.0
"""

CONTRACT = {
    "scenario": str,
    "supervisor": str,
    "duration_s": float,
    "scenario_duration_s": float,
    "cycles": int,
    "turnover": bool,
    "min_margin": float,
    "restricted_s": float,
    "distance_m": float,
    "final_pose": list,
    "end_reason": str,
}


def test_benign_ramp_report(write_scenario):
    """An 8 deg ramp at 0.6 m/s: no turnover, the whole duration, distance = integral of |v|."""
    r = drive(load_scenario(write_scenario(RAMP)))
    rep = r.report
    for key, typ in CONTRACT.items():
        assert isinstance(rep[key], typ), key
    assert rep["turnover"] is False and rep["turnover_kind"] is None and rep["turnover_t_s"] is None
    assert rep["end_reason"] == "duration" and rep["duration_s"] == 6.0 and rep["cycles"] == 60
    assert rep["supervisor"] == "none" and rep["restricted_s"] == 0.0
    # 0.6 m/s after a 0.4 s ramp at a_c (plus the motor lag): about 0.6 * (6 - 0.2 - 0.05) m
    assert rep["distance_m"] == pytest.approx(0.6 * 5.75, abs=0.03)
    assert 0 < rep["min_margin"] < 0.35
    assert len(r.record) == 60 and all(len(r.record[c]) == 60 for c in COLUMNS)
    assert math.degrees(float(np.nanmin(r.record["pitch_rad"]))) == pytest.approx(-8.0, abs=1e-3)


def test_same_scenario_same_json(write_scenario):
    """Two runs of the same scenario and seed give byte-identical report JSON."""
    s = load_scenario(write_scenario(RAMP))
    assert json.dumps(drive(s).report) == json.dumps(drive(s).report)


def test_braking_on_descent_is_a_turnover(write_scenario):
    """Braking at a_c on a 22 deg descent with h = 0.7 tips forward: the run ends there."""
    r = drive(load_scenario(write_scenario(DESCENT_BRAKE)))
    rep = r.report
    assert rep["turnover"] is True and rep["turnover_kind"] == "pitch_forward"
    assert rep["end_reason"] == "turnover" and 5.0 < rep["turnover_t_s"] < 5.3
    assert rep["duration_s"] == rep["turnover_t_s"] and rep["min_margin"] < 0
    assert r.record["margin_pitch_forward"][-1] < 0


def test_leaving_the_map_ends_the_run(write_scenario):
    """Driving off the edge ends the run with end_reason off_map, not a crash."""
    text = RAMP.replace("size_m = [9.0, 4.0]", "size_m = [3.0, 4.0]")
    rep = drive(load_scenario(write_scenario(text))).report
    assert rep["end_reason"] == "off_map" and rep["turnover"] is False
    assert rep["duration_s"] < 6.0 and rep["final_pose"][0] < 2.0


def test_deadman_released_stops(write_scenario):
    """With the deadman released the command is zero and the cycles count as stopped."""
    text = RAMP + "[[operator]]\nt_s = 2.0\nv_mps = 0.6\nomega_dps = 0.0\ndeadman = false\n"
    r = drive(load_scenario(write_scenario(text)))
    assert r.report["stopped_s"] == pytest.approx(4.0)
    assert r.record["v_mps"][-1] == pytest.approx(0.0, abs=1e-6)


def test_record_roundtrip(tmp_path, write_scenario):
    """A saved record loads back with the same columns and metadata."""
    r = drive(load_scenario(write_scenario(RAMP)))
    r.record.save(tmp_path / "rec.npz")
    back = RunRecord.load(tmp_path / "rec.npz")
    assert back.meta == r.record.meta and back.cycle_period_s == pytest.approx(0.1)
    for c in COLUMNS:
        assert np.array_equal(back[c], r.record[c], equal_nan=True), c


def test_cli_writes_the_report(tmp_path, write_scenario):
    """python -m sim drive writes the report file atomically and exits 0 even on a turnover."""
    out = tmp_path / "r.json"
    p = write_scenario(DESCENT_BRAKE)
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "sim",
            "drive",
            str(p),
            "--report",
            str(out),
            "--log-format",
            "json",
        ],
        check=False,
        capture_output=True,
        text=True,
    )
    assert res.returncode == 0, res.stderr
    assert json.loads(out.read_text())["turnover_kind"] == "pitch_forward"
