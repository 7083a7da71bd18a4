"""The random families: seeded, valid, and hazardous / benign as promised."""

import tomllib

import numpy as np
import pytest

from sim.drive import drive
from sim.families import generate, tables
from sim.scenario import load_scenario, scenario_from_mapping
from sim.toml_writer import dumps


def test_seeded_and_prefix_stable():
    """The same seed gives the same members, member i does not depend on count, seeds differ."""
    a = tables("hazardous", 3, 6)
    assert a == tables("hazardous", 3, 6)
    assert tables("hazardous", 3, 3) == a[:3]
    assert tables("hazardous", 4, 3) != a[:3]


def test_unknown_family_is_an_error():
    """An unknown family name is refused with the list of families."""
    with pytest.raises(ValueError, match="hazardous"):
        tables("scary", 0, 1)


def test_hazardous_majority_turns_over_unsupervised():
    """At least half of the hazardous family turns over under `none`, and not every kind always."""
    reports = [drive(s).report for s in generate("hazardous", 7, 24)]
    share = sum(r["turnover"] for r in reports) / len(reports)
    assert share >= 0.5
    kinds = {r["turnover_kind"] for r in reports if r["turnover"]}
    assert len(kinds) >= 3  # pitch and roll hazards, both sides


def test_benign_needs_no_restriction():
    """The benign family never turns over and keeps at least 0.1 g of margin everywhere."""
    for s in generate("benign", 7, 10):
        rep = drive(s).report
        assert not rep["turnover"] and rep["end_reason"] == "duration"
        assert rep["min_margin"] > 0.1, s.name


def test_toml_roundtrip(tmp_path):
    """A member written as TOML loads back into the same scenario."""
    t = tables("hazardous", 2, 2)[1]
    text = dumps(t)
    assert tomllib.loads(text) == t
    path = tmp_path / "m.toml"
    path.write_text(text)
    a = load_scenario(path)
    b = scenario_from_mapping(t)
    assert np.array_equal(a.terrain.heights_m, b.terrain.heights_m)
    assert a.operator == b.operator and a.vehicle == b.vehicle and a.render == b.render


def test_benign_turns_stay_within_what_the_camera_can_follow():
    """Every benign operator step turns on a radius of at least BENIGN_MIN_TURN_RADIUS_M."""
    from sim.families import BENIGN_MIN_TURN_RADIUS_M

    steps = [op for t in tables("benign", 1, 40) for op in t["operator"]]
    turning = [op for op in steps if op["omega_dps"] != 0.0]
    assert len(turning) > 40  # the family still turns
    for op in turning:
        radius = op["v_mps"] / np.radians(abs(op["omega_dps"]))
        assert radius >= BENIGN_MIN_TURN_RADIUS_M * 0.99  # rounding of the written values
