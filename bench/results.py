"""``bench/results.json``: its required keys, the issue's targets, the machine, the table.

The file is one JSON object. Every key of ``REQUIRED`` is a number (``machine`` is a string);
each figure's spread (p50/p99, repeats, load average) sits in extra keys beside it. ``table``
renders the figures against their targets (the README's Performance section carries a copy).
"""

from __future__ import annotations

import math
import os
import platform
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

REQUIRED = (
    "vision.320x240.extract_us",
    "vision.320x240.floor_us",
    "vision.320x240.ratio",
    "vision.640x480.extract_us",
    "vision.640x480.floor_us",
    "vision.640x480.ratio",
    "supervisor_us",
    "terrain_update_us",
    "mas_cycle_compute_ms_p99",
    "loopback.rtt_ms_p50",
    "loopback.rtt_ms_p99",
    "loopback.lateness_ms_p99",
    "sim_speed_x",
    "safety.runs",
    "safety.none.turnovers",
    "safety.inclinometer.turnovers",
    "safety.paper.turnovers",
    "safety.full.turnovers",
    "safety.full_restricted_benign_pct",
)


@dataclass(frozen=True)
class Target:
    key: str
    op: str  # "<=", ">=" or "=="
    value: float
    label: str

    def met(self, results: Mapping[str, Any]) -> bool | None:
        x = lookup(results, self.key)
        if not isinstance(x, (int, float)) or isinstance(x, bool) or not math.isfinite(x):
            return None
        if self.op == "<=":
            return x <= self.value
        if self.op == ">=":
            return x >= self.value
        return x == self.value


TARGETS = (
    Target("vision.320x240.ratio", "<=", 6.0, "vision ratio 320x240"),
    Target("vision.640x480.ratio", "<=", 8.0, "vision ratio 640x480"),
    Target("supervisor_us", "<=", 100.0, "supervisor step, full [us]"),
    Target("terrain_update_us", "<=", 1000.0, "terrain update, full [us]"),
    Target("mas_cycle_compute_ms_p99", "<=", 5.0, "MAS cycle compute p99 [ms]"),
    Target("loopback.rtt_ms_p99", "<=", 1.0, "loopback RTT p99 [ms]"),
    Target("loopback.lateness_ms_p99", "<=", 1.5, "loopback lateness p99 [ms]"),
    Target("sim_speed_x", ">=", 20.0, "virtual-time speed [x real time]"),
    Target("safety.full.turnovers", "==", 0.0, "hazardous turnovers, full"),
    Target("safety.hazardous_none_turnover_pct", ">=", 50.0, "hazardous turning over, none [%]"),
    Target("safety.full_restricted_benign_pct", "<=", 5.0, "benign time restricted, full [%]"),
)

# figures without a target that the table also shows
SHOWN = (
    ("loopback.rtt_ms_p50", "loopback RTT p50 [ms]"),
    ("safety.runs", "safety runs"),
    ("safety.none.turnovers", "hazardous turnovers, none"),
    ("safety.inclinometer.turnovers", "hazardous turnovers, inclinometer"),
    ("safety.paper.turnovers", "hazardous turnovers, paper"),
)


def lookup(results: Mapping[str, Any], dotted: str) -> Any:
    d: Any = results
    for k in dotted.split("."):
        d = d.get(k) if isinstance(d, Mapping) else None
    return d


def missing_keys(results: Mapping[str, Any]) -> list[str]:
    """Required keys absent or not numbers (``machine`` must be a non-empty string)."""
    out = [] if isinstance(results.get("machine"), str) and results["machine"] else ["machine"]
    for key in REQUIRED:
        x = lookup(results, key)
        if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
            out.append(key)
    return out


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def machine() -> tuple[str, dict[str, Any]]:
    """The ``machine`` string (CPU model, cores, Python, numpy) and the same as fields."""
    info = {
        "cpu": _cpu_model(),
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "platform": platform.platform(),
    }
    text = f"{info['cpu']}, {info['cores']} cores, Python {info['python']}, numpy {info['numpy']}"
    return text, info


def load_avg() -> list[float]:
    return [round(x, 2) for x in os.getloadavg()]


def _fmt(x: Any) -> str:
    if isinstance(x, bool) or x is None:
        return "-" if x is None else str(x)
    if isinstance(x, int):
        return str(x)
    if isinstance(x, float):
        return f"{x:.3g}" if abs(x) < 1000 else f"{x:.0f}"
    return str(x)


def rows(results: Mapping[str, Any]) -> list[tuple[str, str, str, str, str]]:
    """(figure, value, target, met, spread/conditions) per row of the table."""
    out = []
    for t in TARGETS:
        met = t.met(results)
        out.append(
            (
                t.label,
                _fmt(lookup(results, t.key)),
                f"{t.op} {_fmt(t.value)}",
                "-" if met is None else ("yes" if met else "NO"),
                spread(results, t.key),
            )
        )
    for key, label in SHOWN:
        out.append((label, _fmt(lookup(results, key)), "", "", spread(results, key)))
    return out


def spread(results: Mapping[str, Any], key: str) -> str:
    """A short note on a figure's spread and the machine's load when it was measured."""
    notes = results.get("notes", {})
    note = notes.get(key) if isinstance(notes, Mapping) else None
    return str(note) if note else ""


def table_markdown(results: Mapping[str, Any]) -> str:
    head = "| figure | value | target | met | spread, conditions |\n|---|---|---|---|---|\n"
    body = "".join(f"| {a} | {b} | {c} | {d} | {e} |\n" for a, b, c, d, e in rows(results))
    foot = f"\nMachine: {results.get('machine', '?')}"
    if results.get("written_utc"):
        foot += f"; written {results['written_utc']}"
    if isinstance(results.get("load_avg_end"), list):
        foot += f"; load average at the end {'/'.join(map(str, results['load_avg_end']))}"
    ended = results.get("section_utc")
    if isinstance(ended, Mapping) and ended:
        foot += "; sections ended " + ", ".join(f"{k} {str(v)[11:16]}" for k, v in ended.items())
    if results.get("quick"):
        foot += "; --quick: sizes for a smoke test, the figures mean nothing"
    return head + body + foot + ".\n"


def print_table(results: Mapping[str, Any]) -> None:
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    t = Table(title=escape(f"bench/results.json ({results.get('machine', '?')})"))
    for col in ("figure", "value", "target", "met", "spread, conditions"):
        t.add_column(col, overflow="fold")
    for a, b, c, d, e in rows(results):
        style = "red" if d == "NO" else ("green" if d == "yes" else "")
        t.add_row(*(escape(x) for x in (a, b, c, d, e)), style=style)
    Console(width=140).print(t)
