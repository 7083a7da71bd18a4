"""The loopback demo's report (DESIGN.md §6): the virtual-time fields plus the link's.

The vehicle's truth (turnover, margins, distance, pose, the MAS's counters) comes from the
``mas run --sim`` child's report and is merged in unchanged; ``restricted_s`` and ``stopped_s``
come from the RCS's own decisions (rcs.daemon.accounting), ``supervisor`` is the mode the RCS ran
and ``link`` holds the RCS side's round trip and counts. Nothing is ever made up: without the
MAS report the truth fields are null and ``error`` says why.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

# The virtual-time report's fields, in its order (sim.report.build_report).
TRUTH_FIELDS = (
    "duration_s",
    "cycles",
    "turnover",
    "turnover_t_s",
    "turnover_kind",
    "min_margin",
    "min_margin_t_s",
)
MAS_FIELDS = (
    "commands_accepted",
    "packets_rejected",
    "watchdog_trips",
    "watchdog_latency_ms_max",
    "ta_ms_p99",
    "lateness_ms_p99",
    "deadline_misses",
    "envelope_interventions",
    "envelope_active_s",
)


def _r(x: float | None, nd: int = 6) -> float | None:
    if x is None or not math.isfinite(x):
        return None
    v = round(float(x), nd)
    return 0.0 if v == 0 else v


def end_reason(mas_reason: Any, *, interrupted: bool, reached_duration: bool) -> str:
    """The run's end: the vehicle's own end (turnover, off the map) wins, then a Ctrl-C, then
    the scenario's duration (the RCS ends the run there; the MAS only saw a SIGTERM)."""
    if mas_reason in ("turnover", "off_map"):
        return str(mas_reason)
    if interrupted:
        return "interrupted"
    if reached_duration:
        return "duration"
    return str(mas_reason) if isinstance(mas_reason, str) else "error"


def build_demo_report(
    *,
    scenario: str,
    supervisor: str,
    scenario_duration_s: float,
    mas_report: Mapping[str, Any] | None,
    restricted_s: float,
    stopped_s: float,
    link: Mapping[str, Any],
    rcs: Mapping[str, Any],
    interrupted: bool,
    reached_duration: bool,
    error: str | None = None,
) -> dict[str, Any]:
    """The demo report; ``link`` is ``LinkStats.report()`` of the RCS's link."""
    mas = dict(mas_report or {})
    rejected = mas.get("packets_rejected")
    mas_rejected = (
        sum(v for v in rejected.values() if isinstance(v, int))
        if isinstance(rejected, Mapping)
        else None
    )
    report: dict[str, Any] = {
        "scenario": scenario,
        "supervisor": supervisor,
    }
    report["duration_s"] = mas.get("duration_s")
    report["scenario_duration_s"] = _r(scenario_duration_s)
    for k in TRUTH_FIELDS[1:]:
        report[k] = mas.get(k)
    report["restricted_s"] = _r(restricted_s, 3)
    report["stopped_s"] = _r(stopped_s, 3)
    report["distance_m"] = mas.get("distance_m")
    report["final_pose"] = mas.get("final_pose")
    report["end_reason"] = end_reason(
        mas.get("end_reason"), interrupted=interrupted, reached_duration=reached_duration
    )
    if error is not None and report["end_reason"] not in ("turnover", "off_map"):
        report["end_reason"] = "error" if not interrupted else "interrupted"
    report["runner"] = "loopback"
    report["link"] = {
        "rtt_ms_p50": link.get("rtt_ms_p50"),
        "rtt_ms_p99": link.get("rtt_ms_p99"),
        "sent": link.get("sent"),
        "received": link.get("received"),
        # what the robot refused, in total (packets_rejected breaks it down by reason)
        "rejected": mas_rejected,
        "rcs_rejected": link.get("rejected"),
        "rcs_packets_rejected": link.get("packets_rejected", {}),
    }
    for k in MAS_FIELDS:
        report[k] = mas.get(k)
    for k, v in mas.items():  # whatever else the MAS reports (latency lists, p50/p99, ...)
        if k not in report and k not in ("restricted_s", "stopped_s", "supervisor", "runner"):
            report[k] = v
    report["mas_supervisor"] = mas.get("supervisor")
    report["rcs"] = dict(rcs)
    report["mas_report"] = "merged" if mas_report is not None else "missing"
    report["error"] = error
    return report


def summary_lines(report: Mapping[str, Any]) -> list[str]:
    """A readable summary of a demo report, only from what the report holds."""

    def num(key: str, fmt: str, unit: str = "") -> str:
        v = report.get(key)
        return "unknown" if not isinstance(v, (int, float)) else f"{v:{fmt}}{unit}"

    link = report.get("link") if isinstance(report.get("link"), Mapping) else {}
    assert isinstance(link, Mapping)
    lines = [f"scenario {report.get('scenario')}, supervisor {report.get('supervisor')}"]
    turnover = report.get("turnover")
    if turnover is True:
        lines.append(
            f"TURNOVER: {report.get('turnover_kind')} at t = {num('turnover_t_s', '.2f', ' s')}"
        )
    elif turnover is False:
        lines.append("no turnover")
    else:
        lines.append("turnover: unknown (no vehicle report from the MAS)")
    lines.append(
        f"ran {num('duration_s', '.1f', ' s')} of {num('scenario_duration_s', '.1f', ' s')}"
        f" (end: {report.get('end_reason')}), distance {num('distance_m', '.2f', ' m')}"
    )
    lines.append(
        f"min stability margin {num('min_margin', '.3f', ' g')}, restricted "
        f"{num('restricted_s', '.1f', ' s')}, stopped {num('stopped_s', '.1f', ' s')}"
    )

    def ms(v: Any) -> str:
        return "unknown" if not isinstance(v, (int, float)) else f"{v:.2f} ms"

    lines.append(
        f"link RTT p50 {ms(link.get('rtt_ms_p50'))}, p99 {ms(link.get('rtt_ms_p99'))}; "
        f"sent {link.get('sent')}, received {link.get('received')}, "
        f"rejected by the robot {link.get('rejected')}"
    )
    lines.append(
        f"T_a p99 {ms(report.get('ta_ms_p99'))}, cycle lateness p99 "
        f"{ms(report.get('lateness_ms_p99'))}, deadline misses {report.get('deadline_misses')}"
    )
    env = report.get("envelope_interventions")
    if env is not None:
        lines.append(f"robot-side envelope interventions {env}")
    if report.get("error"):
        lines.append(f"ERROR: {report.get('error')}")
    return lines
