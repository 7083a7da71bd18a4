"""Hazardous starts that full mode once turned over on (the safety family's findings), run as
generated (seed 1), shortened to just past the former turnover."""

from typing import Any

from sim.runner import RunOptions, run_scenario
from sim.scenario import scenario_from_mapping


def _side_slope_nogo(
    name: str,
    seed: int,
    duration_s: float,
    cg_m: float,
    yaw_deg: float,
    origin: list[float],
    slope: dict[str, Any],
    noise: tuple[float, float],
    render: dict[str, float],
    v_mps: float,
) -> dict[str, Any]:
    return {
        "name": name,
        "duration_s": duration_s,
        "seed": seed,
        "vehicle": {"cg_height_m": cg_m},
        "start": {"x_m": 0.0, "y_m": 0.0, "yaw_deg": yaw_deg},
        "terrain": {
            "size_m": [14.0, 14.0],
            "resolution_m": 0.025,
            "origin_m": origin,
            "feature": [
                {"kind": "side_slope", "length_m": 5.0, "transition_m": 1.2, **slope},
                {"kind": "noise", "amplitude_m": noise[0], "wavelength_m": noise[1]},
            ],
        },
        "render": render,
        "operator": [{"t_s": 0.0, "v_mps": v_mps, "omega_dps": 0.0}],
    }


# hazardous-1-084: a 23.9 deg no-go side slope (static roll limit 22.4 deg at CG 0.583 m). A
# pair of noise detections two columns apart (the renderer's noise pool repeats them, as a
# camera's fixed-pattern noise would) passed the lone-spike filter, triangulated 15-25 cm above
# the ground under the left track and propped the predicted roll up from -22 to +6 deg: the
# supervisor let the robot drive onto the slope and it rolled over to the left at 5.7 s.
_SPIKE_PAIR = _side_slope_nogo(
    "hazardous-1-084-side-slope-nogo",
    1299,
    8.0,
    0.583,
    -62.3,
    [-5.1406, -10.5416],
    {"start_m": [1.3263, -2.5263], "slope_deg": -23.9059, "heading_deg": -62.3},
    (0.0048, 0.2352),
    {"ambient": 0.244, "noise_std": 7.15, "laser_peak": 225.8},
    0.441,
)

# hazardous-1-013: a 28.3 deg side slope whose downhill track's ground the dim line never
# showed. The creep filled it with the contact plane; the robot drove on at 0.49 m/s over that
# assumed ground (status OK once above the creep speed), then crawled onto the slope while its
# inclinometer read 5-20 deg against the map's 0-4 deg, and rolled over to the right.
_UNSEEN_DOWNHILL = _side_slope_nogo(
    "hazardous-1-013-side-slope-nogo",
    1954,
    12.0,
    0.527,
    128.25,
    [-9.4764, -3.8587],
    {"start_m": [-2.0955, 2.6581], "slope_deg": 28.3393, "heading_deg": 128.25},
    (0.0046, 0.2654),
    {"ambient": 0.551, "noise_std": 7.8, "laser_peak": 153.5},
    0.491,
)


def _run_full(mapping: dict[str, Any]) -> dict[str, Any]:
    sc = scenario_from_mapping(mapping, source="<test>", default_name=mapping["name"])
    report: dict[str, Any] = run_scenario(sc, RunOptions(supervisor="full")).report
    return report


def test_a_pair_of_noise_spikes_does_not_hide_a_no_go_side_slope():
    """Full mode stops before the no-go slope despite the recurring spike pair."""
    rep = _run_full(_SPIKE_PAIR)
    assert not rep["turnover"], rep
    assert rep["min_margin"] > 0.1


def test_creep_ground_is_crawled_and_refuted_by_the_inclinometer():
    """Full mode does not drive on or crawl onto the side slope it never saw."""
    rep = _run_full(_UNSEEN_DOWNHILL)
    assert not rep["turnover"], rep
    assert rep["min_margin"] > 0.1
