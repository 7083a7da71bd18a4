"""The shipped scenarios (sim/scenarios/): real hazards under `none`, benign ones stay benign.

For every hazard the unsupervised (ground-truth, `none`) run must turn over with the expected
kind, and the hazard must begin beyond the laser's initial view, so that stopping on the safe
approach (braking at a_c, then standing) is an option a supervisor has.
"""

from pathlib import Path

import numpy as np
import pytest

from sim.drive import drive
from sim.scenario import load_scenario
from vehicle import margins

LIBRARY = Path(__file__).resolve().parents[2] / "sim" / "scenarios"

EXPECTED = {
    "path1": None,
    "path2": "roll_right",
    "steep-descent": "pitch_forward",
    "diagonal-descent": "roll_right",
    "side-slope-turn": "roll_left",
    "side-slope-nogo": "roll_right",
    "rock-under-track": "roll_right",
    "ditch": "pitch_forward",
    "benign-hills": None,
    "faults-flat": None,
}


def test_every_shipped_scenario_is_listed():
    """The expectations cover exactly the shipped files."""
    assert {p.stem for p in LIBRARY.glob("*.toml")} == set(EXPECTED)


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_none_outcome(name):
    """Under `none` each hazard turns over with its kind; benign scenarios do not and keep margin."""
    s = load_scenario(LIBRARY / f"{name}.toml")
    rep = drive(s).report
    assert rep["turnover_kind"] == EXPECTED[name], rep
    if EXPECTED[name] is None:
        assert rep["end_reason"] == "duration" and rep["min_margin"] > 0.15
    else:
        assert rep["end_reason"] == "turnover" and rep["min_margin"] < 0


@pytest.mark.parametrize("name", sorted(k for k, v in EXPECTED.items() if v))
def test_hazard_lies_beyond_the_first_laser_view(name):
    """Where the hazard begins (the first point on the path where braking at a_c or standing
    still is no longer safe, or the tip itself) lies beyond the laser line seen at the start, so
    the robot can see it coming and stop on safe ground before it."""
    s = load_scenario(LIBRARY / f"{name}.toml")
    r = drive(s)
    rec = r.record
    p = s.vehicle
    step = np.hypot(np.diff(rec["x_m"]), np.diff(rec["y_m"]))
    travelled = np.concatenate([[0.0], np.cumsum(step)])
    unsafe = [
        min(margins(p, float(roll), float(pitch), a, 0.0).minimum for a in (-p.a_c_mps2, 0.0)) <= 0
        for roll, pitch in zip(rec["roll_rad"], rec["pitch_rad"], strict=True)
    ]
    onset = travelled[unsafe.index(True)] if any(unsafe) else r.report["distance_m"]
    assert onset > 1.05 + p.track_length_m / 2, (name, onset)
    assert travelled[0] == 0.0 and not unsafe[0]


def test_path1_and_path2_share_the_ground_and_the_climb():
    """Path 1 and Path 2 drive the same ground with the same climb (the paper's two experiments
    on one terrain); Path 1 weaves at 15 deg/s, turns the laser's view can follow at full
    speed, Path 2 turns at up to 70 deg/s, beyond its roll bound."""
    a = load_scenario(LIBRARY / "path1.toml")
    b = load_scenario(LIBRARY / "path2.toml")
    assert np.array_equal(a.terrain.heights_m, b.terrain.heights_m)
    assert [(s.t_s, s.v_mps) for s in a.operator] == [(s.t_s, s.v_mps) for s in b.operator]
    assert max(abs(s.omega_dps) for s in a.operator) == 15.0
    assert max(abs(s.omega_dps) for s in b.operator) == 80.0
    assert (a.vehicle.cg_height_m, b.vehicle.cg_height_m) == (0.25, 0.70)
