"""The ``mas run --report`` JSON, written atomically on exit (SIGTERM included). Pure.

Field order follows the virtual-time report (sim.report.build_report, DESIGN.md §6), then the
daemon's own fields. In loopback mode the vehicle's truth comes from the simulated world; on the
robot those fields are absent. ``restricted_s`` and ``stopped_s`` are null: they are defined on
the RCS supervisor's decisions, which only the RCS knows (``rcs demo`` fills them in).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from mas.daemon.samples import SampleStats

if TYPE_CHECKING:
    from sim.report import RunOutcome


def _r(x: float | None, nd: int = 6) -> float | None:
    if x is None or not math.isfinite(x):
        return None
    v = round(float(x), nd)
    return 0.0 if v == 0 else v


@dataclass
class DaemonTotals:
    """Everything the report needs besides the world's truth."""

    runner: str  # "loopback" or "robot"
    end_reason: str
    supervisor: str | None
    envelope: str  # "on", or "off" (--unsafe)
    cycle_period_s: float
    duration_s: float  # real time from ready to the end
    cycles: int
    commands_accepted: int
    link: dict[str, Any]
    watchdog_trips: int
    watchdog_latency_ms: SampleStats
    ta_ms: SampleStats
    lateness_ms: SampleStats
    deadline_misses: int
    skipped_cycles: int
    envelope_interventions: int
    envelope_active_s: float
    extra: dict[str, Any] = field(default_factory=dict)


def build_mas_report(
    t: DaemonTotals,
    *,
    scenario: str | None = None,
    scenario_duration_s: float | None = None,
    outcome: RunOutcome | None = None,
) -> dict[str, Any]:
    lat = t.watchdog_latency_ms
    report: dict[str, Any] = {}
    if outcome is not None:
        x, y, yaw = outcome.final_pose
        report.update(
            {
                "scenario": scenario,
                "supervisor": t.supervisor,
                "duration_s": _r(outcome.duration_s),
                "scenario_duration_s": _r(scenario_duration_s),
                "cycles": t.cycles,
                "turnover": outcome.turnover_kind is not None,
                "turnover_t_s": _r(outcome.turnover_t_s),
                "turnover_kind": outcome.turnover_kind,
                "min_margin": _r(outcome.min_margin),
                "min_margin_t_s": _r(outcome.min_margin_t_s),
                "restricted_s": None,
                "stopped_s": None,
                "distance_m": _r(outcome.distance_m),
                "final_pose": [_r(x), _r(y), _r(math.degrees(yaw), 3)],
                "end_reason": outcome.end_reason
                if outcome.end_reason in ("turnover", "off_map")
                else t.end_reason,
            }
        )
    else:
        report.update(
            {
                "supervisor": t.supervisor,
                "duration_s": _r(t.duration_s),
                "cycles": t.cycles,
                "restricted_s": None,
                "stopped_s": None,
                "end_reason": t.end_reason,
            }
        )
    report.update(
        {
            "runner": t.runner,
            "envelope": t.envelope,
            "cycle_period_s": t.cycle_period_s,
            "run_time_s": _r(t.duration_s, 3),
            "commands_accepted": t.commands_accepted,
            "packets_rejected": t.link.get("packets_rejected", {}),
            "link": {k: v for k, v in t.link.items() if k != "packets_rejected"},
            "watchdog_trips": t.watchdog_trips,
            "watchdog_latency_ms_max": _r(lat.max, 3),
            "watchdog_latency_ms_p50": _r(lat.percentile(50), 3),
            "watchdog_latency_ms_p99": _r(lat.percentile(99), 3),
            "watchdog_latency_ms": [round(v, 3) for v in lat.values()],
            "ta_ms_p50": _r(t.ta_ms.percentile(50), 3),
            "ta_ms_p99": _r(t.ta_ms.percentile(99), 3),
            "ta_ms_max": _r(t.ta_ms.max, 3),
            "lateness_ms_p50": _r(t.lateness_ms.percentile(50), 4),
            "lateness_ms_p99": _r(t.lateness_ms.percentile(99), 4),
            "lateness_ms_max": _r(t.lateness_ms.max, 4),
            "deadline_misses": t.deadline_misses,
            "skipped_cycles": t.skipped_cycles,
            "envelope_interventions": t.envelope_interventions,
            "envelope_active_s": _r(t.envelope_active_s, 3),
        }
    )
    report.update(t.extra)
    return report
