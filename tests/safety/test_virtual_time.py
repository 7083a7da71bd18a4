"""The envelope in the virtual-time runner: it saves `none` on hazardous shipped scenarios and
leaves the RCS's own `full` supervisor alone on benign ones (issue 9's acceptance runs)."""

import json
from pathlib import Path

import pytest

from sim.cli import main as sim_main
from sim.runner import RunOptions, run_scenario
from sim.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = ROOT / "sim" / "scenarios"
SHARED = Path("/work/shared/scenarios")


@pytest.mark.parametrize("name", ["path2", "steep-descent", "side-slope-turn"])
def test_envelope_prevents_the_turnover_none_suffers(name):
    """RCS `none` turns the robot over with the envelope off and not with it on."""
    sc = load_scenario(SCENARIOS / f"{name}.toml")
    off = run_scenario(sc, RunOptions(supervisor="none", envelope=False)).report
    on = run_scenario(sc, RunOptions(supervisor="none", envelope=True)).report
    assert off["turnover"] is True and off["envelope_interventions"] == 0
    assert on["turnover"] is False and on["min_margin"] > 0
    assert on["envelope_interventions"] > 0 and on["envelope_active_s"] > 0
    assert on["envelope_cutoff"] is None  # the bounds did it, not the last resort


BENIGN = [
    SCENARIOS / "path1.toml",
    SCENARIOS / "benign-hills.toml",
    SCENARIOS / "faults-flat.toml",
]
if (SHARED / "example-ramp.toml").exists():
    BENIGN.append(SHARED / "example-ramp.toml")


@pytest.mark.parametrize("path", BENIGN, ids=lambda p: p.stem)
def test_full_supervisor_is_never_clamped_on_benign_ground(path):
    """With the RCS in `full` mode the envelope never changes a command on benign scenarios,
    and the run is the same as without it (minimal interference)."""
    sc = load_scenario(path)
    on = run_scenario(sc, RunOptions(supervisor="full", envelope=True)).report
    off = run_scenario(sc, RunOptions(supervisor="full", envelope=False)).report
    assert on["envelope_interventions"] == 0 and on["envelope_active_s"] == 0.0
    assert on["envelope_reasons"] == {} and on["envelope_cutoff"] is None
    assert on["distance_m"] == off["distance_m"] and on["turnover"] is off["turnover"] is False


def test_runner_measures_the_rcs_alone_by_default(tmp_path):
    """`python -m sim run` has the envelope off unless `--envelope on`; both report the fields."""
    sc = SCENARIOS / "steep-descent.toml"
    off, on = tmp_path / "off.json", tmp_path / "on.json"
    assert sim_main(["run", str(sc), "--supervisor", "none", "--report", str(off)]) == 0
    args = ["run", str(sc), "--supervisor", "none", "--envelope", "on", "--report", str(on)]
    assert sim_main(args) == 0
    r_off, r_on = json.loads(off.read_text()), json.loads(on.read_text())
    assert r_off["envelope"] == "off" and r_off["turnover"] is True
    assert r_on["envelope"] == "on" and r_on["turnover"] is False
    assert r_on["envelope_interventions"] > 0 and r_off["envelope_interventions"] == 0
