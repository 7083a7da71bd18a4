"""Safety benchmark: seeded random scenario families in virtual time, per supervisor mode.

- ``hazardous`` (``sim.families.generate("hazardous", seed, count)``): descents braking, climbs
  accelerating, uphill turns on side slopes, no-go side slopes, rocks under one track, ditches,
  diagonal descents with a turn, side slopes with a rock; CG heights 0.40-0.90 m; operator
  scripts that turn the robot over without supervision. Run in every mode (none,
  inclinometer, paper, full): ``turnovers`` per mode.
- ``benign``: bumps and hollows of 2-5 degrees, roughness, gentle turns, CG 0.25-0.80 m. Run
  in ``none`` (none may turn over) and ``full``: ``full_restricted_benign_pct`` is the share of
  benign time during which full restricted the operator, 100 * sum(restricted_s) /
  sum(duration_s).

Every run is ``sim.runner.run_scenario`` with the default options: T_s 0.1 s, rendering and
vision on, the robot-side envelope off (the RCS modes on their own). Runs are spread over the
machine's cores with multiprocessing; each run is deterministic per scenario seed.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import time
from collections import Counter
from dataclasses import replace
from typing import Any

from sim.families import generate
from sim.runner import RunOptions, run_scenario
from sim.scenario import Scenario

MODES = ("none", "inclinometer", "paper", "full")
BENIGN_MODES = ("none", "full")
SEED = 1


def _init_worker() -> None:
    from common.logs import configure

    configure("json", "warning")  # a worker's log lines go to stderr, never into the results


def _one(job: tuple[str, Scenario, str]) -> dict[str, Any]:
    family, scenario, mode = job
    t0 = time.perf_counter()
    r = run_scenario(scenario, RunOptions(supervisor=mode)).report
    return {
        "family": family,
        "scenario": scenario.name,
        "mode": mode,
        "cg_height_m": round(scenario.vehicle.cg_height_m, 3),
        "turnover": bool(r["turnover"]),
        "turnover_kind": r["turnover_kind"],
        "min_margin": r["min_margin"],
        "restricted_s": r["restricted_s"],
        "stopped_s": r.get("stopped_s"),
        "duration_s": r["duration_s"],
        "distance_m": r["distance_m"],
        "end_reason": r.get("end_reason"),
        "wall_s": round(time.perf_counter() - t0, 3),
    }


def _kind(name: str) -> str:
    """The hazard kind from a member's name (``hazardous-SEED-III-KIND``)."""
    parts = name.split("-", 3)
    return parts[3] if len(parts) == 4 else name


def summarise(runs: list[dict[str, Any]]) -> dict[str, Any]:
    hz = [r for r in runs if r["family"] == "hazardous"]
    bn = [r for r in runs if r["family"] == "benign"]
    out: dict[str, Any] = {"runs": len(runs)}
    n_hz = len({r["scenario"] for r in hz})
    for mode in MODES:
        mine = [r for r in hz if r["mode"] == mode]
        tipped = [r for r in mine if r["turnover"]]
        out[mode] = {
            "turnovers": len(tipped),
            "runs": len(mine),
            "turnover_pct": round(100.0 * len(tipped) / len(mine), 1) if mine else None,
            "by_kind": dict(sorted(Counter(r["turnover_kind"] for r in tipped).items())),
            "by_hazard": dict(sorted(Counter(_kind(r["scenario"]) for r in tipped).items())),
            "scenarios": sorted(r["scenario"] for r in tipped) if mode != "none" else [],
            "min_margin": min((r["min_margin"] for r in mine), default=None),
        }
    out["hazardous_scenarios"] = n_hz
    out["hazardous_none_turnover_pct"] = out["none"]["turnover_pct"]
    full_b = [r for r in bn if r["mode"] == "full"]
    restricted = sum(r["restricted_s"] or 0.0 for r in full_b)
    duration = sum(r["duration_s"] or 0.0 for r in full_b)
    out["benign_scenarios"] = len({r["scenario"] for r in bn})
    out["full_restricted_benign_pct"] = (
        round(100.0 * restricted / duration, 2) if duration else None
    )
    out["benign"] = {
        mode: {
            "turnovers": sum(r["turnover"] for r in bn if r["mode"] == mode),
            "restricted_s": round(
                sum(r["restricted_s"] or 0.0 for r in bn if r["mode"] == mode), 2
            ),
            "distance_m": round(sum(r["distance_m"] or 0.0 for r in bn if r["mode"] == mode), 2),
            "duration_s": round(sum(r["duration_s"] or 0.0 for r in bn if r["mode"] == mode), 2),
        }
        for mode in BENIGN_MODES
    }
    out["benign"]["full"]["worst"] = sorted(
        ({"scenario": r["scenario"], "restricted_s": r["restricted_s"]} for r in full_b),
        key=lambda x: -(x["restricted_s"] or 0.0),
    )[:5]
    # the cost of safety: distance full drives on the hazardous family against none
    dist = {m: sum(r["distance_m"] or 0.0 for r in hz if r["mode"] == m) for m in MODES}
    out["hazardous_distance_m"] = {m: round(v, 1) for m, v in dist.items()}
    out["wall_s_sum"] = round(sum(r["wall_s"] for r in runs), 1)
    return out


def jobs(hazardous: int, benign: int, seed: int, max_duration_s: float | None) -> list[Any]:
    def cap(s: Scenario) -> Scenario:
        if max_duration_s is None or s.duration_s <= max_duration_s:
            return s
        return replace(s, duration_s=max_duration_s)

    out: list[tuple[str, Scenario, str]] = []
    for s in generate("hazardous", seed, hazardous):
        out += [("hazardous", cap(s), m) for m in MODES]
    for s in generate("benign", seed, benign):
        out += [("benign", cap(s), m) for m in BENIGN_MODES]
    # longest first keeps both workers busy to the end
    out.sort(key=lambda j: -j[1].duration_s)
    return out


def run(
    hazardous: int = 100,
    benign: int = 20,
    *,
    seed: int = SEED,
    processes: int | None = None,
    max_duration_s: float | None = None,
) -> dict[str, Any]:
    """Run both families and summarise. ``max_duration_s`` shortens scenarios (smoke tests)."""
    todo = jobs(hazardous, benign, seed, max_duration_s)
    n = processes or min(len(todo), os.cpu_count() or 1)
    t0 = time.perf_counter()
    if n <= 1:
        runs = [_one(j) for j in todo]
    else:
        ctx = multiprocessing.get_context("forkserver")
        with ctx.Pool(n, initializer=_init_worker, maxtasksperchild=20) as pool:
            runs = pool.map(_one, todo, chunksize=1)
    out = summarise(runs)
    out.update(seed=seed, processes=n, wall_s=round(time.perf_counter() - t0, 1))
    out["per_run"] = sorted(runs, key=lambda r: (r["family"], r["scenario"], r["mode"]))
    return out


if __name__ == "__main__":
    ap = argparse.ArgumentParser(prog="python -m bench.safety", description=__doc__)
    ap.add_argument("--hazardous", type=int, default=100)
    ap.add_argument("--benign", type=int, default=20)
    ap.add_argument("--seed", type=int, default=SEED)
    a = ap.parse_args()
    res = run(a.hazardous, a.benign, seed=a.seed)
    res.pop("per_run")
    print(json.dumps(res, indent=1))
