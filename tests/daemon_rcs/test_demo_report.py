"""The loopback demo report: the MAS's truth merged, the RCS's own figures, nothing made up."""

from typing import Any

from rcs.daemon.demo_report import build_demo_report, end_reason, summary_lines

MAS = {
    "scenario": "path2",
    "supervisor": "full",
    "duration_s": 14.1,
    "cycles": 141,
    "turnover": False,
    "turnover_t_s": None,
    "turnover_kind": None,
    "min_margin": 0.04,
    "min_margin_t_s": 9.3,
    "restricted_s": None,
    "stopped_s": None,
    "distance_m": 2.5,
    "final_pose": [2.4, 0.1, 12.0],
    "end_reason": "interrupted",
    "commands_accepted": 280,
    "packets_rejected": {"bad_tag": 2, "replay": 1},
    "watchdog_trips": 0,
    "watchdog_latency_ms_max": None,
    "ta_ms_p99": 6.5,
    "lateness_ms_p99": 0.4,
    "deadline_misses": 0,
    "envelope_interventions": 0,
    "envelope_active_s": 0.0,
    "watchdog_latency_ms_p50": None,
}
LINK = {
    "rtt_ms_p50": 0.5,
    "rtt_ms_p99": 1.2,
    "sent": 300,
    "received": 150,
    "rejected": 0,
    "packets_rejected": {},
}


def build(**kw: Any) -> dict[str, Any]:
    args: dict[str, Any] = dict(
        scenario="path2",
        supervisor="full",
        scenario_duration_s=14.0,
        mas_report=MAS,
        restricted_s=9.25,
        stopped_s=0.2,
        link=LINK,
        rcs={"decisions": 400},
        interrupted=False,
        reached_duration=True,
    )
    args.update(kw)
    return build_demo_report(**args)


def test_truth_from_the_mas_and_accounting_from_the_rcs():
    """Vehicle fields come from the MAS report; restricted/stopped and link from the RCS."""
    r = build()
    for k in ("duration_s", "cycles", "turnover", "min_margin", "distance_m", "final_pose"):
        assert r[k] == MAS[k]
    assert (r["restricted_s"], r["stopped_s"]) == (9.25, 0.2)
    assert r["link"]["rtt_ms_p50"] == 0.5 and r["link"]["sent"] == 300
    assert r["link"]["rejected"] == 3  # the robot's total; packets_rejected breaks it down
    assert r["packets_rejected"] == {"bad_tag": 2, "replay": 1}
    assert r["ta_ms_p99"] == 6.5 and r["deadline_misses"] == 0
    assert r["end_reason"] == "duration" and r["runner"] == "loopback"
    assert r["watchdog_latency_ms_p50"] is None  # extra MAS fields pass through
    assert r["error"] is None and r["mas_report"] == "merged"
    assert r["scenario_duration_s"] == 14.0


def test_missing_mas_report_leaves_truth_unknown():
    """Without the MAS report the truth is null, the error says why and the summary says unknown."""
    r = build(mas_report=None, error="the MAS wrote no report", reached_duration=False)
    assert r["turnover"] is None and r["min_margin"] is None and r["distance_m"] is None
    assert r["end_reason"] == "error" and r["mas_report"] == "missing"
    text = "\n".join(summary_lines(r))
    assert "turnover: unknown" in text and "ERROR: the MAS wrote no report" in text
    assert "no turnover" not in text


def test_end_reason_priority():
    """The vehicle's own end wins, then a Ctrl-C, then the scenario's duration."""
    assert end_reason("turnover", interrupted=True, reached_duration=True) == "turnover"
    assert end_reason("interrupted", interrupted=True, reached_duration=False) == "interrupted"
    assert end_reason("interrupted", interrupted=False, reached_duration=True) == "duration"
    assert end_reason("off_map", interrupted=False, reached_duration=False) == "off_map"


def test_summary_shows_turnover_and_figures():
    """A turnover is stated with its kind and time; figures come from the report."""
    mas = dict(MAS, turnover=True, turnover_kind="roll_right", turnover_t_s=9.4)
    mas["end_reason"] = "turnover"
    text = "\n".join(summary_lines(build(mas_report=mas)))
    assert "TURNOVER: roll_right at t = 9.40 s" in text
    assert "RTT p50 0.50 ms, p99 1.20 ms" in text and "T_a p99 6.50 ms" in text
    assert "restricted 9.2 s" in text or "restricted 9.3 s" in text
