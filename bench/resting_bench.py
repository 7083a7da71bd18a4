"""Benchmark: the shared rigid-track resting-pose solver (vehicle.pose) on both of its workloads.

- ``sim``: the simulator's layout, 36 samples per track (2 cm) and 11 poses per call (one
  ``VehicleSim.advance`` of 10 steps plus the D_tr look-ahead), and the 2-pose start-up call;
- ``terrain``: the MAS terrain model's layout, 11 samples per track (7 cm) and 27 poses per
  cycle (the corridor of bench.terrain_bench).

Heights are rough random-walk profiles (the solver's cost does not depend on their values beyond
the balanced-rest branch). ``run()`` returns the median µs per solve for each; ``python -m
bench.resting_bench`` prints the JSON. Medians of wall time on a shared machine: compare ratios.
"""

from __future__ import annotations

import json
import statistics
import time

import numpy as np

from vehicle.pose import RestingSolver, track_sample_offsets

HALF_WIDTH_M = 0.24
WORKLOADS = {"sim": (0.02, (11, 2)), "terrain": (0.07, (27,))}


def _median_us(solver: RestingSolver, z: np.ndarray, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        solver.solve_tracks(z)
        times.append(time.perf_counter() - t)
    return statistics.median(times) * 1e6


def run(repeats: int = 2000) -> dict[str, float]:
    rng = np.random.default_rng(0)
    out: dict[str, float] = {}
    for name, (spacing, pose_counts) in WORKLOADS.items():
        x = track_sample_offsets(0.70, spacing)
        solver = RestingSolver(x, HALF_WIDTH_M)
        for poses in pose_counts:
            left = np.cumsum(rng.normal(0.0, 0.01, (x.size, poses)), axis=0)
            z = np.stack((left, left + rng.normal(0.0, 0.01, left.shape)))
            out[f"{name}_n{x.size}_p{poses}_us"] = round(_median_us(solver, z, repeats), 1)
    return out


if __name__ == "__main__":
    print(json.dumps(run()))
