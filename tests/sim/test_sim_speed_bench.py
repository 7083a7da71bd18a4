"""bench.sim_speed: the virtual-time speed benchmark's JSON (structure, not timing)."""

from bench.sim_speed import run


def test_quick_run_reports_speed_per_scenario_and_the_outcome():
    """The quick run gives the speed factor, its per-scenario figures, the load and path2's
    full-mode outcome (no turnover: the benchmark drives the real runner)."""
    res = run(quick=True)
    assert res["sim_speed_x"] > 0 and res["sim_speed_cpu_x"] > 0
    assert res["mode"] == "full" and res["render"] is True
    p2 = res["scenarios"]["path2"]
    assert p2["sim_s"] > 10 and p2["wall_s"] > 0 and p2["runs"] == 1
    assert p2["speed_x"] == res["sim_speed_x"]
    assert p2["turnover_kind"] is None and p2["min_margin"] > 0
    assert set(res["load_avg"]) == {"before", "after"}
