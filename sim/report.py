"""The run report (DESIGN.md §6 JSON) from a run's outcome and its per-cycle record.

Shared by every runner so the fields mean the same thing everywhere. Floats are rounded to
fixed decimals so the same scenario and seed give byte-identical JSON.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np

from common.files import atomic_write_json
from sim.record import RunRecord

EndReason = Literal["duration", "turnover", "off_map", "interrupted"]


@dataclass(frozen=True)
class RunOutcome:
    """How a run ended, from the simulator's truth."""

    end_reason: EndReason
    duration_s: float  # simulated time actually run
    distance_m: float  # integral of |v| dt
    final_pose: tuple[float, float, float]  # x_m, y_m, yaw_rad
    min_margin: float  # units of g, over every simulation step
    min_margin_t_s: float | None
    turnover_t_s: float | None
    turnover_kind: str | None


RESTRICT_V_MPS = 1e-3  # DESIGN.md §6 restricted_s thresholds
RESTRICT_OMEGA_RAD_S = math.radians(0.1)


def differs_from_none(v_out: float, omega_out: float, v_none: float, omega_none: float) -> bool:
    """Whether a supervisor's output differs from what `none` would command from the same state
    by more than 1e-3 m/s or 0.1 deg/s (a cycle that counts towards ``restricted_s``)."""
    return (
        abs(v_out - v_none) > RESTRICT_V_MPS or abs(omega_out - omega_none) > RESTRICT_OMEGA_RAD_S
    )


def _r(x: float | None, nd: int = 6) -> float | None:
    if x is None or not math.isfinite(x):
        return None
    v = round(float(x), nd)
    return 0.0 if v == 0 else v  # no "-0.0"


def build_report(
    scenario_name: str,
    supervisor: str,
    scenario_duration_s: float,
    outcome: RunOutcome,
    record: RunRecord,
    **extra: Any,
) -> dict[str, Any]:
    """The report object: the contract fields first, then runner-specific ``extra`` fields."""
    ts = record.cycle_period_s
    x, y, yaw = outcome.final_pose
    report: dict[str, Any] = {
        "scenario": scenario_name,
        "supervisor": supervisor,
        "duration_s": _r(outcome.duration_s),
        "scenario_duration_s": _r(scenario_duration_s),
        "cycles": len(record),
        "turnover": outcome.turnover_kind is not None,
        "turnover_t_s": _r(outcome.turnover_t_s),
        "turnover_kind": outcome.turnover_kind,
        "min_margin": _r(outcome.min_margin),
        "min_margin_t_s": _r(outcome.min_margin_t_s),
        "restricted_s": _r(ts * int(np.count_nonzero(record["restricted"]))),
        "stopped_s": _r(ts * int(np.count_nonzero(record["stopped"]))),
        "distance_m": _r(outcome.distance_m),
        "final_pose": [_r(x), _r(y), _r(math.degrees(yaw), 3)],
        "end_reason": outcome.end_reason,
    }
    report.update(extra)
    return report


def write_report(path: str | Path, report: dict[str, Any]) -> None:
    """Write the report once, atomically (a reader never sees half a file)."""
    atomic_write_json(path, report)
