"""Benign starts that full mode once deadlocked on (the safety family's findings)."""

from sim.runner import RunOptions, run_scenario
from sim.scenario import scenario_from_mapping

# benign-1-000's start (seed 1): gentle rolling ground and a saturated glare band across the
# top of the image (the sky), brighter than the laser line below it.
_GLARE_START = {
    "name": "benign-glare-start",
    "duration_s": 3.0,
    "seed": 1891,
    "vehicle": {"cg_height_m": 0.497},
    "start": {"x_m": 0.0, "y_m": 0.0, "yaw_deg": -28.8},
    "terrain": {
        "size_m": [14.0, 14.0],
        "resolution_m": 0.025,
        "origin_m": [-3.4948, -8.927],
        "feature": [
            {
                "kind": "bump",
                "center_m": [2.036, -1.65],
                "radius_m": 2.499,
                "height_m": -0.0709,
                "yaw_deg": -28.8,
            },
            {"kind": "noise", "amplitude_m": 0.0035, "wavelength_m": 0.3403},
        ],
    },
    "render": {
        "ambient": 0.275,
        "noise_std": 6.93,
        "laser_peak": 125.5,
        "glare": [
            {"kind": "band", "col_px": 205.1, "row_px": 26.5, "radius_px": 25.6, "peak": 247.9}
        ],
    },
    "operator": [{"t_s": 0.0, "v_mps": 0.79, "omega_dps": 0.0}],
}


def test_glare_band_above_the_line_does_not_deadlock_the_start():
    """With the sky saturating the top of the image, full mode sees the line and drives."""
    sc = scenario_from_mapping(_GLARE_START, source="<test>", default_name="benign-glare-start")
    rep = run_scenario(sc, RunOptions(supervisor="full")).report
    assert not rep["turnover"]
    assert rep["distance_m"] > 1.5  # was 0.0: every column rejected as glare, terrain unknown
    assert rep["restricted_s"] <= 0.3
