"""bench/vision_bench.py produces the figures the report and bench/results.json use."""

import json
import subprocess
import sys

from bench.vision_bench import calibration, timing


def test_timing_reports_medians_and_ratio():
    """timing() gives extract_us, floor_us and their ratio for a rendered frame."""
    t = timing(320, 240, samples=5)
    assert t["extract_us"] > 0 and t["floor_us"] > 0
    assert abs(t["ratio"] - t["extract_us"] / t["floor_us"]) < 0.01


def test_calibration_errors_are_small():
    """The rendered calibration chain recovers the truth within the documented bounds."""
    c = calibration(views=12)
    assert abs(c["intrinsics"]["fx_err_px"]) < 1.5 and abs(c["intrinsics"]["cx_err_px"]) < 2
    assert c["laser_plane_floor"]["normal_err_deg"] < 0.2
    assert c["laser_plane_board"]["offset_err_mm"] < 2.0


def test_main_prints_json():
    """`python -m bench.vision_bench` prints one JSON document with every section."""
    p = subprocess.run(
        [sys.executable, "-m", "bench.vision_bench"], capture_output=True, text=True, check=True
    )
    out = json.loads(p.stdout)
    assert {"320x240", "640x480", "conditions", "calibration"} <= set(out)
    assert out["320x240"]["ratio"] > 0 and out["conditions"]["320x240"]["clean"]["median_px"] < 0.2
