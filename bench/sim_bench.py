"""Simulator benchmark: render time, vehicle step time, ground-truth speed, family outcomes.

``run() -> dict`` measures, in this process:

- ``render_ms`` (median per 320x240 frame over drives on the shipped scenarios), ``_p90``, and
  ``render_640_ms``; ``raycast_ms`` (the laser march + visibility part alone);
- ``vehicle_step_us`` (VehicleSim.advance per 10 ms step, in 10-step calls) and
  ``world_step_us`` (SimWorld.drive per step: plus the referee and the inclinometer);
- ``ground_truth_speed_x`` (simulated / wall time of the ground-truth driver over the library)
  and ``sim_with_render_speed_x`` (T_s over one cycle of render + 10 world steps: the
  simulator's share of the virtual-time runner);
- ``library``: per shipped scenario, the `none` outcome (turnover kind, min margin);
- ``hazardous`` / ``benign``: the share of each random family that turns over under `none`.

Timings are medians of wall time (perf_counter) on a shared machine: compare ratios, not
absolute figures. ``python -m bench.sim_bench`` prints the JSON.
"""

from __future__ import annotations

import json
import math
import statistics
import time
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from sim.drive import drive
from sim.families import generate
from sim.laser_raycast import march, visible_from
from sim.render import LaserRenderer, RenderConditions
from sim.scenario import Scenario, load_scenario
from sim.vehicle import VehicleSim, VehicleState
from sim.world import SimWorld
from vehicle.frames import rotation

LIBRARY = Path(__file__).resolve().parent.parent / "sim" / "scenarios"
RENDER_SCENARIOS = ("benign-hills", "rock-under-track", "path1", "side-slope-turn")


def _states(s: Scenario, seconds: float) -> list[VehicleState]:
    """The true states, one per cycle, of the first ``seconds`` of the ground-truth run."""
    rec = drive(s).record
    return [rec.state(i) for i in range(min(len(rec), round(seconds / rec.cycle_period_s)))]


def _median_ms(fn: Any, items: list[Any], repeats: int = 3) -> tuple[float, float]:
    times = []
    for _ in range(repeats):
        for it in items:
            t = time.perf_counter()
            fn(it)
            times.append(time.perf_counter() - t)
    return statistics.median(times) * 1e3, float(np.percentile(times, 90)) * 1e3


def _render_bench() -> dict[str, float]:
    frames: list[tuple[LaserRenderer, VehicleState]] = []
    big: list[tuple[LaserRenderer, VehicleState]] = []
    for name in RENDER_SCENARIOS:
        s = load_scenario(LIBRARY / f"{name}.toml")
        states = _states(s, 5.0)
        r = LaserRenderer(s.terrain, s.render, seed=s.seed)
        frames += [(r, st) for st in states]
        wide = RenderConditions(width_px=640, height_px=480)
        r640 = LaserRenderer(s.terrain, wide, seed=s.seed)
        big += [(r640, st) for st in states[::3]]
    med, p90 = _median_ms(lambda f: f[0].render(f[1]), frames)
    med640, _ = _median_ms(lambda f: f[0].render(f[1]), big, repeats=1)

    def cast(f: tuple[LaserRenderer, VehicleState]) -> None:
        r, st = f
        r_wb = rotation(st.roll_rad, st.pitch_rad, st.yaw_rad)
        o = r._origin_b @ r_wb.T + st.position_w
        dirs = r._dirs_b @ r_wb.T
        t, _ = march(r.terrain, o, dirs, r.conditions.max_range_m, 0.02)
        visible_from(r.terrain, r._camera_b @ r_wb.T + st.position_w, o + t[:, None] * dirs, 0.02)

    ray, _ = _median_ms(cast, frames)
    return {
        "render_ms": round(med, 3),
        "render_ms_p90": round(p90, 3),
        "render_640_ms": round(med640, 3),
        "raycast_ms": round(ray, 3),
        "render_frames": len(frames),
    }


def _step_bench() -> dict[str, float]:
    s = load_scenario(LIBRARY / "benign-hills.toml")
    sim = VehicleSim(s.vehicle, s.terrain, s.motor, ahead_m=(s.vehicle.d_tr_m,))
    per_call = []
    for k in range(120):
        t = time.perf_counter()
        sim.advance(0.7, math.radians(15.0 if (k // 20) % 2 else -15.0), 10)
        per_call.append(time.perf_counter() - t)
    world = SimWorld(s, render=False)
    per_cycle = []
    for k in range(120):
        t = time.perf_counter()
        world.drive(0.7, math.radians(15.0 if (k // 20) % 2 else -15.0), 0.1)
        per_cycle.append(time.perf_counter() - t)
    return {
        "vehicle_step_us": round(statistics.median(per_call) / 10 * 1e6, 2),
        "world_step_us": round(statistics.median(per_cycle) / 10 * 1e6, 2),
    }


def _library() -> tuple[dict[str, Any], float]:
    out: dict[str, Any] = {}
    simulated = wall = 0.0
    for path in sorted(LIBRARY.glob("*.toml")):
        s = load_scenario(path)
        t = time.perf_counter()
        rep = drive(s).report
        wall += time.perf_counter() - t
        simulated += rep["duration_s"]
        out[s.name] = {
            "turnover_kind": rep["turnover_kind"],
            "min_margin": rep["min_margin"],
            "end_reason": rep["end_reason"],
            "cg_height_m": s.vehicle.cg_height_m,
        }
    return out, simulated / wall


def _family(name: str, seed: int, count: int) -> dict[str, Any]:
    scenarios = generate(name, seed, count)
    reports = [drive(s).report for s in scenarios]
    kinds: Counter[str] = Counter()
    tipped: Counter[str] = Counter()
    for s, r in zip(scenarios, reports, strict=True):
        hazard = s.name.split("-", 3)[-1] if name == "hazardous" else "benign"
        kinds[hazard] += 1
        tipped[hazard] += int(r["turnover"])
    return {
        "seed": seed,
        "count": count,
        "turnover_share": round(sum(r["turnover"] for r in reports) / count, 4),
        "min_margin_of_survivors": min(
            (r["min_margin"] for r in reports if not r["turnover"]), default=None
        ),
        "by_hazard": {k: {"count": kinds[k], "turnovers": tipped[k]} for k in sorted(kinds)},
    }


def run() -> dict[str, Any]:
    render = _render_bench()
    steps = _step_bench()
    library, speed = _library()
    cycle_ms = render["render_ms"] + 10 * steps["world_step_us"] / 1e3
    return {
        **render,
        **steps,
        "ground_truth_speed_x": round(speed, 1),
        "sim_with_render_speed_x": round(100.0 / cycle_ms, 1),
        "library": library,
        "hazardous": _family("hazardous", 1, 60),
        "benign": _family("benign", 1, 30),
    }


if __name__ == "__main__":
    print(json.dumps(run(), indent=2))
