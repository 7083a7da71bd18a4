"""The virtual-time runner with the real MAS and RCS cores and link."""

import json
from dataclasses import replace
from pathlib import Path

import pytest

from protocol.faults import FaultConfig
from sim.runner import RunOptions, run_scenario
from sim.scenario import load_scenario

SCENARIOS = Path(__file__).resolve().parents[2] / "sim" / "scenarios"


@pytest.fixture(scope="module")
def path2():
    return load_scenario(SCENARIOS / "path2.toml")


def test_deterministic_per_seed(path2):
    """The same scenario and seed give identical reports."""
    short = replace(path2, duration_s=2.0)
    a = run_scenario(short, RunOptions(supervisor="full")).report
    b = run_scenario(short, RunOptions(supervisor="full")).report
    assert json.dumps(a) == json.dumps(b)
    assert a["cycles"] == 20 and a["runner"] == "virtual-time"


def test_path2_full_prevents_the_turnover_none_suffers(path2):
    """On the paper's Path 2 the unsupervised robot turns over and full mode prevents it."""
    none = run_scenario(path2, RunOptions(supervisor="none")).report
    full = run_scenario(path2, RunOptions(supervisor="full")).report
    assert none["turnover"] is True and none["min_margin"] < 0
    assert full["turnover"] is False and full["min_margin"] > 0
    assert full["restricted_s"] > 0 and full["distance_m"] > 1.0


def test_lossy_link_still_drives_and_stops_safely(path2):
    """Through 20 % loss each way the command stream keeps the robot driving, without a turnover."""
    short = replace(path2, duration_s=5.0)
    res = run_scenario(short, RunOptions(supervisor="full", link=FaultConfig(drop=0.2)))
    rep = res.report
    assert rep["turnover"] is False and rep["distance_m"] > 0.5
    assert res.mas.gate.rejected_out_of_order == 0 or res.mas.gate.accepted > 0
    assert rep["link"]["sent"] > 0


def test_link_drop_latches_the_stop():
    """A link_drop fault stops the robot by the MAS watchdog, and it stays stopped afterwards."""
    sc = load_scenario(SCENARIOS / "faults-flat.toml")
    res = run_scenario(sc, RunOptions(supervisor="full"))
    rec = res.record
    assert res.mas.gate.watchdog_trips >= 1
    assert res.mas.stats.watchdog_latency_ms and max(res.mas.stats.watchdog_latency_ms) < 400
    assert abs(float(rec["v_mps"][-1])) < 0.05  # latched: the script's stick never went neutral
