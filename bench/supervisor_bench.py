"""Supervisor step time per mode (median and p99, microseconds).

A realistic full-mode cycle: 8 corridor samples (one remembered hazard, one behind), a live CG
height, measured acceleration for the inclinometer compensation, and timing values, stepped at
T_s. Each step is timed on its own with perf_counter_ns; the figure the brief asks for is the
full-mode median (<= 100 us). Run: ``python -m bench.supervisor_bench`` (prints JSON).
"""

from __future__ import annotations

import json
import math
import statistics
import time
from typing import Any

import structlog

from common.logs import configure
from rcs.supervisor import Intent, Measured, Mode, Supervisor, SupervisorConfig
from vehicle import VehicleParams
from vehicle.prediction import SampleFlag, TerrainPrediction, TerrainSample, TerrainStatus

R = math.radians
STEPS = 4000
WARMUP = 200


def _prediction(k: int) -> TerrainPrediction:
    wobble = 0.02 * math.sin(0.1 * k)  # inputs change every cycle, as they do on a robot
    samples = [
        TerrainSample(-0.35, R(3.0), R(-2.0), SampleFlag.BEHIND),
        TerrainSample(0.0, R(4.0) + wobble, R(2.0), SampleFlag.CURRENT),
        TerrainSample(0.15, R(5.0) + wobble, R(3.0), SampleFlag.FILLED),
        TerrainSample(0.35, R(7.0), R(4.0) + wobble),
        TerrainSample(0.55, R(9.0), R(2.0)),
        TerrainSample(0.75, R(12.0) + wobble, R(-3.0)),
        TerrainSample(0.95, R(26.0), R(0.0), SampleFlag.REMEMBERED),
        TerrainSample(1.15, R(8.0), R(-6.0)),
    ]
    return TerrainPrediction(
        TerrainStatus.OK,
        tuple(samples),
        unknown_distance_m=1.3,
        sensed_distance_m=1.3,
        known_behind_m=0.6,
    )


def time_mode(mode: Mode, steps: int = STEPS) -> dict[str, float]:
    sup = Supervisor(mode, VehicleParams(), SupervisorConfig())
    predictions = [_prediction(k) for k in range(64)]
    times: list[float] = []
    for k in range(steps + WARMUP):
        terrain = predictions[k % 64]
        state = Measured(
            v_mps=0.4 + 0.1 * math.sin(0.05 * k),
            omega_rad_s=0.2,
            roll_rad=R(4.0),
            pitch_rad=R(2.0),
            a_mps2=0.3,
            cg_height_m=0.70 if k % 500 < 250 else 0.65,
            terrain_age_s=0.04,
            ta_s=0.03,
            rtt_s=0.0005,
        )
        intent = Intent(0.86 * math.sin(0.01 * k) ** 2, 0.8 * math.sin(0.013 * k))
        t0 = time.perf_counter_ns()
        sup.step(0.1 * (k + 1), intent, terrain, state)
        t1 = time.perf_counter_ns()
        if k >= WARMUP:
            times.append((t1 - t0) / 1000.0)
    times.sort()
    return {
        "median_us": round(statistics.median(times), 2),
        "p99_us": round(times[int(0.99 * (len(times) - 1))], 2),
    }


def run() -> dict[str, Any]:
    if not structlog.is_configured():  # keep stdout for the JSON result
        configure("json", "warning")
    modes = {m.value: time_mode(m) for m in Mode}
    return {"supervisor_us": modes["full"]["median_us"], "steps": STEPS, "modes": modes}


if __name__ == "__main__":
    print(json.dumps(run(), indent=2))
