"""The example configs in deploy/ load cleanly."""

from pathlib import Path

from mas.config import load_mas_config
from rcs.config import load_rcs_config

DEPLOY = Path(__file__).resolve().parent.parent / "deploy"


def test_examples_load():
    """deploy/*.example.toml validate against the daemons' schemas."""
    mas = load_mas_config(DEPLOY / "mas.example.toml")
    assert mas.vehicle.cg_height_m == 0.70
    assert mas.inclinometer == type(mas.inclinometer)()  # the example spells out the defaults
    assert mas.terrain == type(mas.terrain)()
    assert load_rcs_config(DEPLOY / "rcs.example.toml").link.peer.endswith(":47800")
