"""Virtual-time speed: simulated seconds per wall-clock second of the full runner.

``run(quick=False) -> dict`` runs shipped scenarios through ``sim.runner.run_scenario`` exactly
as ``python -m sim run SCENARIO --supervisor full`` does: the real MAS and RCS cores, the
encoded and authenticated link, camera rendering and laser-line vision on, full mode, the
default cycle and motor periods. Nothing is turned off or coarsened for the benchmark.

Each scenario is run once to warm up (imports, the terrain's block-max map, work buffers), then
``repeats`` times; a run's speed is its simulated duration over its wall time (perf_counter).
The figures:

- ``sim_speed_x``: the median over all timed runs of all scenarios of simulated / wall time;
- ``sim_speed_cpu_x``: the same over process CPU time (less sensitive to other work on a
  shared machine; the wall figure is the contract);
- ``scenarios``: per scenario the simulated seconds, the median wall and CPU seconds, its
  speed factors and the outcome (turnover kind, min margin: a speed-up must not change them);
- ``load_avg``: the 1-minute load average before and after, and ``cpus``.

``python -m bench.sim_speed [--quick]`` prints the JSON. ``quick`` runs path2 once, without the
warm-up (a smoke test: its figure is pessimistic); the default is three timed repeats of path2
and benign-hills.
"""

from __future__ import annotations

import json
import os
import statistics
import sys
import time
from pathlib import Path
from typing import Any

from sim.runner import RunOptions, run_scenario
from sim.scenario import load_scenario

LIBRARY = Path(__file__).resolve().parent.parent / "sim" / "scenarios"
SCENARIOS = ("path2", "benign-hills")
REPEATS = 3


def _load() -> float:
    try:
        return round(os.getloadavg()[0], 2)
    except OSError:  # not every platform has one
        return float("nan")


def _scenario(
    name: str, repeats: int, warm_up: bool
) -> tuple[dict[str, Any], list[float], list[float]]:
    scenario = load_scenario(LIBRARY / f"{name}.toml")
    opts = RunOptions(supervisor="full", render=True)
    if warm_up:
        run_scenario(scenario, opts)  # not timed
    walls, cpus = [], []
    report: dict[str, Any] = {}
    for _ in range(repeats):
        w0, c0 = time.perf_counter(), time.process_time()
        report = run_scenario(scenario, opts).report
        walls.append(time.perf_counter() - w0)
        cpus.append(time.process_time() - c0)
    sim_s = float(report["duration_s"])
    wall, cpu = statistics.median(walls), statistics.median(cpus)
    entry = {
        "sim_s": sim_s,
        "wall_s": round(wall, 4),
        "cpu_s": round(cpu, 4),
        "speed_x": round(sim_s / wall, 2),
        "speed_cpu_x": round(sim_s / cpu, 2),
        "runs": repeats,
        "turnover_kind": report["turnover_kind"],
        "min_margin": report["min_margin"],
    }
    return entry, [sim_s / w for w in walls], [sim_s / c for c in cpus]


def run(quick: bool = False) -> dict[str, Any]:
    names = SCENARIOS[:1] if quick else SCENARIOS
    repeats = 1 if quick else REPEATS
    load_before = _load()
    per: dict[str, Any] = {}
    speeds: list[float] = []
    cpu_speeds: list[float] = []
    for name in names:
        per[name], s, c = _scenario(name, repeats, warm_up=not quick)
        speeds += s
        cpu_speeds += c
    return {
        "sim_speed_x": round(statistics.median(speeds), 2),
        "sim_speed_cpu_x": round(statistics.median(cpu_speeds), 2),
        "target_x": 20.0,
        "mode": "full",
        "render": True,
        "quick": quick,
        "scenarios": per,
        "load_avg": {"before": load_before, "after": _load()},
        "cpus": os.cpu_count(),
    }


if __name__ == "__main__":
    print(json.dumps(run(quick="--quick" in sys.argv[1:]), indent=2))
