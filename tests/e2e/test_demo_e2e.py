"""The loopback demo, end to end: rcs demo starts mas run --sim and drives the scenario."""

import json
import subprocess

import pytest

from tests.e2e.procs import DATA, ENV, RCS, ROOT

pytestmark = pytest.mark.e2e


def test_full_demo_run(tmp_path):
    """A headless demo of a short scenario: exit 0, the robot drove, the report merges the
    vehicle's truth with the link figures, plots from both recordings."""
    report = tmp_path / "demo.json"
    plots = tmp_path / "plots"
    argv = [*RCS, "demo", "--scenario", str(DATA / "flat-drive.toml"), "--headless"]
    argv += ["--report", str(report), "--plots", str(plots), "--log-level", "warning"]
    p = subprocess.run(
        argv, cwd=ROOT, env=ENV, capture_output=True, text=True, timeout=120, check=False
    )
    assert p.returncode == 0, p.stdout + p.stderr[-2000:]
    r = json.loads(report.read_text())
    assert r["end_reason"] == "duration" and r["turnover"] is False and r["error"] is None
    assert r["runner"] == "loopback" and r["supervisor"] == "full"
    assert r["distance_m"] > 1.0  # 4 s at up to 0.6 m/s
    assert r["min_margin"] > 0 and r["cycles"] >= 30
    assert r["restricted_s"] is not None and r["stopped_s"] < 1.0
    link = r["link"]
    assert link["rtt_ms_p50"] is not None and link["rtt_ms_p99"] >= link["rtt_ms_p50"]
    assert link["sent"] > 50 and link["received"] > 30 and link["rejected"] == 0
    assert r["ta_ms_p99"] is not None and r["deadline_misses"] is not None
    assert r["commands_accepted"] > 50 and r["packets_rejected"] == {}
    assert (plots / "signals.png").exists() and (plots / "path.png").exists()
    assert "no turnover" in p.stdout and "link RTT" in p.stdout
