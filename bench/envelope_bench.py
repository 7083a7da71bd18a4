"""What the robot-side envelope adds to the MAS cycle (issue 9: at most 1 ms).

Runs shipped scenarios in virtual time with the RCS in ``none`` (so the envelope clamps often,
its dearest case) and in ``full``, each with the envelope on and off, and times every
``MasCore.sense`` and ``MasCore.motor_output`` call with perf_counter_ns. Per MAS cycle (one
sense, then the motor steps until the next) the work is sense + the sum of its motor steps.

- ``envelope_added_ms``: the envelope's own per-cycle work (``SafetyEnvelope.sense`` plus its
  ``motor`` calls, timed directly), median and p99 over all cycles of the envelope-on runs, in
  wall time; ``envelope_added_cpu_ms`` the same in thread CPU time (on a machine shared with
  other work the wall-time tail is mostly preemption);
- ``motor_output_us`` / ``sense_ms``: the whole calls, envelope on and off, median and p99, and
  ``on_minus_off`` of those (the trajectories differ between on and off, so these differences
  include a little terrain-model noise; the direct figure above is the one to quote).

Run: ``python -m bench.envelope_bench`` (prints JSON).
"""

from __future__ import annotations

import json
import statistics
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import structlog

from common.logs import configure
from mas.core import MasCore
from mas.safety.guard import SafetyEnvelope
from sim.runner import RunOptions, run_scenario
from sim.scenario import load_scenario

SCENARIOS = Path(__file__).resolve().parents[1] / "sim" / "scenarios"
DEFAULT = ("path2", "side-slope-turn", "benign-hills")


def _pct(xs: list[float], q: float) -> float:
    if not xs:
        return 0.0
    s = sorted(xs)
    return s[min(len(s) - 1, round(q * (len(s) - 1)))]


def _summary(xs: list[float], nd: int = 4) -> dict[str, float]:
    return {
        "p50": round(statistics.median(xs), nd) if xs else 0.0,
        "p99": round(_pct(xs, 0.99), nd),
    }


class _Timer:
    """Time of every call to the wrapped methods (ms), tagged with the call's ``now``: wall
    time, and the thread's CPU time (which a machine shared with other work does not inflate)."""

    def __init__(self) -> None:
        self.calls: dict[str, list[tuple[float, float]]] = {}
        self.cpu: dict[str, list[tuple[float, float]]] = {}

    def wrap(self, cls: type[Any], name: str) -> Callable[[], None]:
        original = getattr(cls, name)
        key = f"{cls.__name__}.{name}"
        calls = self.calls.setdefault(key, [])
        cpu = self.cpu.setdefault(key, [])
        clock, cpu_clock = time.perf_counter_ns, time.thread_time_ns

        def timed(obj: Any, now: float, *args: Any, **kwargs: Any) -> Any:
            t0, c0 = clock(), cpu_clock()
            out = original(obj, now, *args, **kwargs)
            c1, t1 = cpu_clock(), clock()
            calls.append((now, (t1 - t0) / 1e6))
            cpu.append((now, (c1 - c0) / 1e6))
            return out

        setattr(cls, name, timed)
        return lambda: setattr(cls, name, original)


@contextmanager
def _timed(targets: list[tuple[type[Any], str]]) -> Iterator[_Timer]:
    timer = _Timer()
    undo = [timer.wrap(cls, name) for cls, name in targets]
    try:
        yield timer
    finally:
        for u in undo:
            u()


def _per_cycle(
    sense: list[tuple[float, float]], motor: list[tuple[float, float]], ts: float
) -> list[float]:
    """Sense plus the motor steps that follow it, per cycle (ms)."""
    cycles: dict[int, float] = {}
    for now, ms in sense:
        cycles[round(now / ts)] = cycles.get(round(now / ts), 0.0) + ms
    for now, ms in motor:
        k = int(now / ts + 1e-9)
        if k in cycles:
            cycles[k] += ms
    return list(cycles.values())


def run(
    scenarios: tuple[str, ...] = DEFAULT, modes: tuple[str, ...] = ("none", "full")
) -> dict[str, Any]:
    ts = 0.1
    added: list[float] = []
    added_cpu: list[float] = []
    calls: dict[str, dict[str, list[float]]] = {
        k: {"on": [], "off": []} for k in ("motor_output_us", "sense_ms")
    }
    for name in scenarios:
        sc = load_scenario(SCENARIOS / f"{name}.toml")
        for mode in modes:
            for env in (True, False):
                targets: list[tuple[type[Any], str]] = [
                    (MasCore, "sense"),
                    (MasCore, "motor_output"),
                ]
                if env:
                    targets += [(SafetyEnvelope, "sense"), (SafetyEnvelope, "motor")]
                with _timed(targets) as t:
                    run_scenario(sc, RunOptions(supervisor=mode, envelope=env, cycle_period_s=ts))
                key = "on" if env else "off"
                calls["motor_output_us"][key] += [
                    1e3 * ms for _, ms in t.calls["MasCore.motor_output"]
                ]
                calls["sense_ms"][key] += [ms for _, ms in t.calls["MasCore.sense"]]
                if env:
                    added += _per_cycle(
                        t.calls["SafetyEnvelope.sense"], t.calls["SafetyEnvelope.motor"], ts
                    )
                    added_cpu += _per_cycle(
                        t.cpu["SafetyEnvelope.sense"], t.cpu["SafetyEnvelope.motor"], ts
                    )
    out: dict[str, Any] = {
        "scenarios": list(scenarios),
        "modes": list(modes),
        "cycles": len(added),
        "envelope_added_ms": _summary(added),
        "envelope_added_cpu_ms": _summary(added_cpu),
    }
    for k, v in calls.items():
        on, off = _summary(v["on"]), _summary(v["off"])
        out[k] = {
            "on": on,
            "off": off,
            "on_minus_off": {q: round(on[q] - off[q], 4) for q in ("p50", "p99")},
        }
    return out


if __name__ == "__main__":
    configure("json", "warning")
    structlog.get_logger(__name__)
    print(json.dumps(run(), indent=2))
