"""The sections of ``make bench``: each measures a few figures of ``bench/results.json``.

Every section returns ``(figures, notes)``: the keys it fills in the results (with their spread
in extra keys) and a short note per figure for the table (spread and the load average when it
was measured). ``Config`` holds the sizes; ``Config.quick_config()`` is the smoke-test configuration
(seconds, meaningless figures).
"""

from __future__ import annotations

import statistics
from dataclasses import dataclass
from typing import Any

from bench.results import load_avg

Figures = dict[str, Any]
Notes = dict[str, str]


@dataclass(frozen=True)
class Config:
    repeats: int = 3  # interleaved repeats of the in-process timings (vision, supervisor, terrain)
    vision_samples: int = 200
    supervisor_steps: int = 4000
    terrain_cycles: int = 40
    terrain_passes: int = 5
    loopback_cycles: int = 2200  # at T_s = 20 ms, per repeat
    loopback_repeats: int = 3
    loopback_rt_repeats: int = 1  # one more session at SCHED_FIFO: the load's share of the tail
    loopback_off_repeats: int = 1  # one more with busy polling off: what polling buys
    hazardous: int = 100
    benign: int = 20
    safety_max_duration_s: float | None = None
    quick: bool = False  # the smoke-test sizes: figures mean nothing

    @classmethod
    def quick_config(cls) -> Config:
        return cls(
            quick=True,
            repeats=1,
            vision_samples=20,
            supervisor_steps=300,
            terrain_cycles=12,
            terrain_passes=1,
            loopback_cycles=150,
            loopback_repeats=1,
            loopback_rt_repeats=0,
            loopback_off_repeats=0,
            hazardous=2,
            benign=1,
            safety_max_duration_s=2.0,
        )


def _spread(values: list[float], nd: int = 3) -> dict[str, float]:
    return {
        "median": round(statistics.median(values), nd),
        "min": round(min(values), nd),
        "max": round(max(values), nd),
    }


def _load_note() -> str:
    return f"load {load_avg()[0]}"


def timings(cfg: Config) -> tuple[Figures, Notes]:
    """Vision, supervisor and terrain: in-process timings, repeats interleaved (a burst of load
    from the shared machine hits all three alike), medians over repeats."""
    from bench import supervisor_bench, terrain_bench, vision_bench
    from rcs.supervisor import Mode

    vision: dict[str, list[dict[str, float]]] = {"320x240": [], "640x480": []}
    sup: list[dict[str, float]] = []
    terr: list[dict[str, Any]] = []
    loads: list[float] = []
    for _ in range(cfg.repeats):
        loads.append(load_avg()[0])
        for size, reps in vision.items():
            w, h = (int(x) for x in size.split("x"))
            reps.append(vision_bench.timing(w, h, cfg.vision_samples))
        sup.append(supervisor_bench.time_mode(Mode.FULL, cfg.supervisor_steps))
        terr.append(terrain_bench.run(cfg.terrain_cycles, cfg.terrain_passes))
    load = f"load {statistics.median(loads)}"
    figs: Figures = {"vision": {}}
    notes: Notes = {}
    for size, reps in vision.items():
        ext = [r["extract_us"] for r in reps]
        flo = [r["floor_us"] for r in reps]
        # each repeat's ratio is of figures measured in the same run, interleaved
        rat = [r["ratio"] for r in reps]
        figs["vision"][size] = {
            "extract_us": round(statistics.median(ext), 2),
            "floor_us": round(statistics.median(flo), 2),
            "ratio": round(statistics.median(rat), 3),
            "ratio_repeats": rat,
            "ratio_best": round(min(r["ratio_best"] for r in reps), 3),
            "paper_us": round(statistics.median(r["paper_us"] for r in reps), 2),
        }
        notes[f"vision.{size}.ratio"] = (
            f"{cfg.repeats} repeats {min(rat):.2f}-{max(rat):.2f}; "
            f"extract {statistics.median(ext):.0f} us / floor {statistics.median(flo):.1f} us; {load}"
        )
    med = [s["median_us"] for s in sup]
    p99 = [s["p99_us"] for s in sup]
    figs["supervisor_us"] = round(statistics.median(med), 2)
    figs["supervisor"] = {"median_us": _spread(med, 2), "p99_us": _spread(p99, 2)}
    notes["supervisor_us"] = f"p99 {statistics.median(p99):.0f} us; {load}"
    tu = [t["terrain_update_us"] for t in terr]
    tp = [t["terrain_update_p95_us"] for t in terr]
    figs["terrain_update_us"] = round(statistics.median(tu), 1)
    figs["terrain"] = {
        "update_us": _spread(tu, 1),
        "update_p95_us": _spread(tp, 1),
        "paper_update_us": round(statistics.median(t["paper_update_us"] for t in terr), 1),
        "line_points": terr[0]["line_points"],
    }
    notes["terrain_update_us"] = f"p95 {statistics.median(tp):.0f} us; {load}"
    return figs, notes


def loopback(cfg: Config) -> tuple[Figures, Notes]:
    """The real MAS and RCS processes over 127.0.0.1 at T_s = 20 ms (bench.loopback)."""
    from bench import loopback as lb

    r = lb.run(
        cfg.loopback_cycles,
        cfg.loopback_repeats,
        cfg.loopback_rt_repeats,
        cfg.loopback_off_repeats,
    )
    runs = r.pop("runs")
    loads = [x["load_avg_before"] for x in runs] + [x["load_avg_after"] for x in runs]
    steal = [x["steal_pct"] for x in runs if x["steal_pct"] is not None]
    psi = [x["cpu_pressure_pct"] for x in runs if x.get("cpu_pressure_pct") is not None]
    load = (
        f"load {min(loads)}-{max(loads)}"
        + (f", steal {max(steal)} %" if steal else "")
        + (f", CPU pressure {min(psi)}-{max(psi)} %" if psi else "")
    )
    rt = r.get("realtime")
    rt_note = (
        f"; at SCHED_FIFO: rtt p99 {rt['rtt_ms_p99']}, lateness p99 {rt['lateness_ms_p99']}, "
        f"compute p99 {rt['compute_ms_p99']}"
        if rt
        else ""
    )
    off = r.get("busy_poll_off")
    off_note = (
        f"; busy polling off: rtt p50 {off['rtt_ms_p50']}, p99 {off['rtt_ms_p99']}" if off else ""
    )
    cost = _poll_cost(runs)
    figs: Figures = {
        "mas_cycle_compute_ms_p99": r["compute_ms_p99"],
        "mas_cycle_compute_ms_p50": round(r["compute_ms_p50"], 3),
        "loopback": {
            "rtt_ms_p50": r["rtt_ms_p50"],
            "rtt_ms_p99": r["rtt_ms_p99"],
            "lateness_ms_p99": r["lateness_ms_p99"],
            **{k: v for k, v in r.items() if k not in lb.FIGURES},
            "runs": runs,
        },
    }
    per = "; ".join(f"{x['cycles']} cycles" for x in runs)
    notes: Notes = {
        "mas_cycle_compute_ms_p99": (
            f"p50 {r['compute_ms_p50']:.2f}; runs "
            + "/".join(str(x["compute_ms_p99"]) for x in runs)
            + f"; {load}"
        ),
        "loopback.rtt_ms_p99": (
            "runs "
            + "/".join(str(x["rtt_ms_p99"]) for x in runs)
            + f" ({per}); {load}{off_note}{cost}"
        ),
        "loopback.rtt_ms_p50": "runs " + "/".join(str(x["rtt_ms_p50"]) for x in runs),
        "loopback.lateness_ms_p99": (
            "runs "
            + "/".join(str(x["lateness_ms_p99"]) for x in runs)
            + f"; misses {sum(x['deadline_misses'] for x in runs)}; {load}{rt_note}"
        ),
    }
    return figs, notes


def _poll_cost(runs: list[dict[str, Any]]) -> str:
    """The busy polls' CPU time per poll and hit share, both daemons, over the runs."""
    parts = []
    for side in ("mas", "rcs"):
        polls = [x[f"{side}_busy_poll"] for x in runs if x.get(f"{side}_busy_poll")]
        n = sum(p["polls"] for p in polls)
        if n:
            busy = sum(p["busy_ms_per_poll"] * p["polls"] for p in polls) / n
            hits = 100.0 * sum(p["hits"] for p in polls) / n
            parts.append(f"{side.upper()} {busy:.2f} ms/poll, {hits:.0f} % caught")
    return "; busy polls: " + ", ".join(parts) if parts else ""


def sim_speed(cfg: Config) -> tuple[Figures, Notes]:
    """Simulated seconds per wall second, virtual time, rendering and vision on
    (bench.sim_speed: path2 and benign-hills, full mode)."""
    from bench import sim_speed as ss

    res: dict[str, Any] = ss.run(quick=cfg.quick)
    per = res.get("scenarios")
    each = (
        ", ".join(f"{n} {v.get('speed_x')}x" for n, v in per.items() if isinstance(v, dict))
        if isinstance(per, dict)
        else ""
    )
    cpu = res.get("sim_speed_cpu_x")
    note = "bench.sim_speed" + (f": {each}" if each else "")
    note += f"; CPU-time speed {cpu}x" if cpu is not None else ""
    return {"sim_speed_x": res["sim_speed_x"], "sim_speed": res}, {
        "sim_speed_x": f"{note}; {_load_note()}"
    }


def safety(cfg: Config) -> tuple[Figures, Notes]:
    """The hazardous and benign families in virtual time (bench.safety), on every core."""
    from bench import safety as sf

    r = sf.run(cfg.hazardous, cfg.benign, max_duration_s=cfg.safety_max_duration_s)
    load = _load_note()
    notes: Notes = {
        "safety.full.turnovers": (
            f"{r['hazardous_scenarios']} hazardous scenarios; "
            + (", ".join(r["full"]["scenarios"][:4]) or "none")
            + f"; {load}"
        ),
        "safety.hazardous_none_turnover_pct": f"{r['none']['turnovers']} of {r['none']['runs']}",
        "safety.full_restricted_benign_pct": (
            f"{r['benign']['full']['restricted_s']} s of {r['benign']['full']['duration_s']} s "
            f"over {r['benign_scenarios']} benign scenarios"
        ),
        "safety.runs": f"wall {r['wall_s']} s on {r['processes']} processes",
    }
    return {"safety": r}, notes


SECTIONS = {
    "timings": timings,
    "loopback": loopback,
    "sim_speed": sim_speed,
    "safety": safety,
}
# `--only KEY` accepts a results key or a section name
KEY_TO_SECTION = {
    "vision": "timings",
    "supervisor": "timings",
    "supervisor_us": "timings",
    "terrain": "timings",
    "terrain_update_us": "timings",
    "mas_cycle_compute_ms_p99": "loopback",
    "sim_speed_x": "sim_speed",
    **{k: k for k in SECTIONS},
}
