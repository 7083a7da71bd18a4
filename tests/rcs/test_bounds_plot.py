"""``rcs bounds --plot``: the control-region maps (Fig. 14 / Fig. 17) for the configured vehicle."""

import json
import math

import numpy as np
import pytest

from rcs.cli import main
from rcs.commands.bounds_plot import PITCH_CLASSES, ROLL_CLASSES, classify_grid, plot_region_maps
from vehicle import VehicleParams, bounds_at

PNG = b"\x89PNG\r\n\x1a\n"
CASE_NAMES = {
    "none": {"none"},
    "potential_cw": {"cw_hold", "cw_stop"},
    "potential_ccw": {"ccw"},
    "absolute": {"abs_cw", "abs_ccw"},
}


def test_plot_writes_a_png_with_every_region(tmp_path):
    """At h 0.70 over +/-45 deg all five Table 3 regions and all pitch cases appear, labelled."""
    out = tmp_path / "map.png"
    drawn = plot_region_maps(VehicleParams(), out, step_deg=3.0)
    assert out.read_bytes().startswith(PNG) and out.stat().st_size > 20_000
    assert set(drawn["roll"]) == {c[0] for c in ROLL_CLASSES}
    assert set(drawn["pitch"]) == {c[0] for c in PITCH_CLASSES}
    assert drawn["nogo_cells"] > 0


def test_grid_agrees_with_the_stability_model():
    """Each grid cell's class is what bounds_at says at that roll and pitch."""
    p = VehicleParams()
    rolls, pitches, pitch_idx, roll_idx, nogo = classify_grid(p, 0.0, 40.0, 10.0)
    for i, pitch in enumerate(pitches):
        for j, roll in enumerate(rolls):
            b = bounds_at(p, math.radians(roll), math.radians(pitch), 0.0)
            assert ROLL_CLASSES[roll_idx[i, j]][0] == b.roll_region.value
            assert PITCH_CLASSES[pitch_idx[i, j]][0] in CASE_NAMES[b.pitch_case.value]
            assert nogo[i, j] == b.static_nogo
    j35 = int(np.argmin(abs(rolls - 40.0)))
    assert ROLL_CLASSES[roll_idx[4, j35]][0] == "C1"  # roll 40, pitch 0: left side up, tips right


def test_cli_plot_needs_no_attitude_and_marks_one(tmp_path, capsys):
    """--plot works without --roll-deg/--pitch-deg/--v-mps; with them it marks the point; --json reports."""
    out = tmp_path / "h025.png"
    args = ["bounds", "--plot", str(out), "--cg-height-m", "0.25", "--span-deg", "10", "--json"]
    assert main(args) == 0
    got = json.loads(capsys.readouterr().out)
    assert got["plot"] == str(out) and "A" in got["regions"]["roll"]
    assert out.read_bytes().startswith(PNG)
    assert main([*args, "--roll-deg", "5", "--pitch-deg", "2"]) == 0


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["bounds", "--roll-deg", "0"], "--pitch-deg, --v-mps required"),
        (["bounds", "--plot", "map.jpg"], "PNG"),
        (["bounds", "--plot", "/nonexistent-dir/map.png"], "does not exist"),
        (["bounds", "--plot", "m.png", "--span-deg", "95"], "--span-deg"),
    ],
)
def test_cli_plot_errors(argv, message, capsys):
    """Missing query values, a non-PNG name, a missing directory or a bad span: one line, exit 2."""
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
