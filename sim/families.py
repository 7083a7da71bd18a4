"""Seeded random scenario families for batch safety evaluation (the benchmark's test sets).

``generate(family, seed, count)`` returns ``count`` scenarios; member i depends only on
(family, seed, i), so a longer list extends a shorter one. Families:

- ``hazardous``: one hazard (or two combined) per scenario, with an operator script that drives
  into it as an unsupervised operator would: braking on a steep descent, speeding up on a steep
  climb, turning uphill on a side slope or a diagonal descent, a no-go side slope, a rock under
  one track, a ditch, and a side slope with a rock. CG heights span 0.40..0.90 m, and each
  hazard's severity is drawn around the limit for that height (most exceed it, some do not),
  so a majority but not all turn over under `none`.
- ``benign``: rolling ground (slopes up to ~5 deg), mild roughness and gentle turns (radius >= 3.5 m: what the fixed camera can follow), for the
  same range of CG heights: nothing should need restricting.

Every member is a scenario table in the scenario-file vocabulary (``tables``), so it can be
written out as TOML (``python -m sim generate``) and read back unchanged.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from sim.scenario import Scenario, scenario_from_mapping
from vehicle import G, VehicleParams

FAMILIES = ("hazardous", "benign")
_FAMILY_ID = {"hazardous": 1, "benign": 2}

Table = dict[str, Any]


def generate(family: str, seed: int, count: int) -> list[Scenario]:
    """``count`` validated scenarios of ``family``."""
    return [
        scenario_from_mapping(t, source=f"<{t['name']}>", default_name=t["name"])
        for t in tables(family, seed, count)
    ]


def tables(family: str, seed: int, count: int) -> list[Table]:
    """The scenario tables (as a scenario file would hold them) of ``family``."""
    if family not in FAMILIES:
        raise ValueError(f"family: expected one of {', '.join(FAMILIES)}, got {family!r}")
    if count < 0 or seed < 0:
        raise ValueError("seed and count must be non-negative")
    make = _hazardous if family == "hazardous" else _benign
    return [
        make(np.random.default_rng([seed, _FAMILY_ID[family], i]), seed, i) for i in range(count)
    ]


# --- limits for a CG height (eq 26, 28 on plain slopes) ---


def _pitch_limit_deg(p: VehicleParams, accel: float) -> float:
    """Slope angle s at which (L/2h) cos s - sin s = accel / g: braking (or accelerating) at
    ``accel`` on a descent (climb) steeper than this pitches over."""
    lever = p.track_length_m / (2 * p.cg_height_m)
    # lever cos s - sin s = R cos(s + phi), R = sqrt(lever^2 + 1), phi = atan(1 / lever)
    r = math.hypot(lever, 1.0)
    return math.degrees(math.acos(min(1.0, accel / G / r)) - math.atan2(1.0, lever))


def _roll_static_deg(p: VehicleParams) -> float:
    return math.degrees(math.atan(p.track_width_m / (2 * p.cg_height_m)))


def _vw_ub(p: VehicleParams, roll_deg: float) -> float:
    """(v*omega)_ub on a side slope of ``roll_deg`` (left side up), level pitch (eq 28)."""
    r = math.radians(roll_deg)
    return -G * (math.sin(r) - p.track_width_m / (2 * p.cg_height_m) * math.cos(r))


# --- building blocks ---


def _base(rng: np.random.Generator, name: str, seed: int, h: float, duration: float) -> Table:
    yaw = float(rng.uniform(-180, 180))
    ambient = float(rng.uniform(0.15, 0.6))
    render: Table = {
        "ambient": round(ambient, 3),
        "noise_std": round(float(rng.uniform(2, 8)), 2),
        "laser_peak": round(float(rng.uniform(120, 230)), 1),
    }
    if rng.random() < 0.25:
        render["glare"] = [
            {
                "kind": "blob" if rng.random() < 0.7 else "band",
                "col_px": round(float(rng.uniform(20, 300)), 1),
                "row_px": round(float(rng.uniform(10, 90)), 1),
                "radius_px": round(float(rng.uniform(10, 40)), 1),
                "peak": round(float(rng.uniform(80, 250)), 1),
            }
        ]
    return {
        "name": name,
        "duration_s": duration,
        "seed": seed * 1000 + int(rng.integers(0, 1000)),
        "vehicle": {"cg_height_m": round(h, 3)},
        "start": {"x_m": 0.0, "y_m": 0.0, "yaw_deg": round(yaw, 2)},
        "terrain": {"size_m": [14.0, 14.0], "resolution_m": 0.025, "origin_m": [0.0, 0.0]},
        "render": render,
        "operator": [],
    }


class _Frame:
    """Places features in the scenario's own frame: x along the start heading, y to its left."""

    def __init__(self, table: Table) -> None:
        self.yaw = float(table["start"]["yaw_deg"])
        self.c, self.s = math.cos(math.radians(self.yaw)), math.sin(math.radians(self.yaw))
        # the map: 14 m square centred 4 m ahead of the start
        cx, cy = self.point(4.0, 0.0)
        table["terrain"]["origin_m"] = [round(cx - 7.0, 4), round(cy - 7.0, 4)]
        self.features: list[Table] = table["terrain"].setdefault("feature", [])

    def point(self, x: float, y: float) -> list[float]:
        return [round(x * self.c - y * self.s, 4), round(x * self.s + y * self.c, 4)]

    def add(self, kind: str, **kw: Any) -> None:
        f: Table = {"kind": kind}
        if kind in ("ramp", "side_slope", "step", "ditch"):
            kw.setdefault("heading_deg", 0.0)
        elif kind in ("bump", "rock"):
            kw.setdefault("yaw_deg", 0.0)
        for k, v in kw.items():
            if k in ("start_m", "center_m"):
                f[k] = self.point(*v)
            elif k in ("heading_deg", "yaw_deg"):
                f[k] = round(v + self.yaw, 3)
            else:
                f[k] = round(v, 4) if isinstance(v, float) else v
        self.features.append(f)


def _steps(table: Table, *steps: tuple[float, float, float]) -> None:
    table["operator"] = [
        {"t_s": round(t, 3), "v_mps": round(v, 3), "omega_dps": round(w, 2)} for t, v, w in steps
    ]


def _arrival_s(v: float, distance: float, a_c: float = 1.5) -> float:
    """When a vehicle starting from rest at v (ramped at a_c) has covered ``distance``."""
    t_ramp = v / a_c
    return t_ramp + max(0.0, distance - 0.5 * v * t_ramp) / v


def _roughness(rng: np.random.Generator, frame: _Frame) -> None:
    frame.add(
        "noise",
        amplitude_m=float(rng.uniform(0.002, 0.008)),
        wavelength_m=float(rng.uniform(0.2, 0.5)),
    )


# --- hazardous members ---


def _descent_brake(rng: np.random.Generator, t: Table, f: _Frame, p: VehicleParams) -> None:
    lim = _pitch_limit_deg(p, p.a_c_mps2)
    static = math.degrees(math.atan(p.track_length_m / (2 * p.cg_height_m)))
    slope = float(min(rng.uniform(lim - 2.0, lim + 6.0), static - 1.0))
    d0 = float(rng.uniform(2.0, 3.0))
    f.add("ramp", start_m=(d0, 0.0), length_m=6.0, slope_deg=-slope)
    v = float(rng.uniform(0.5, p.v_max_mps))
    on = float(rng.uniform(0.7, 1.4))  # how far down the slope the operator brakes
    tb = _arrival_s(v, d0 + on)
    _steps(t, (0.0, v, 0.0), (tb, 0.0, 0.0))
    t["duration_s"] = round(tb + 3.0, 2)


def _climb_accel(rng: np.random.Generator, t: Table, f: _Frame, p: VehicleParams) -> None:
    lim = _pitch_limit_deg(p, p.a_c_mps2)
    static = math.degrees(math.atan(p.track_length_m / (2 * p.cg_height_m)))
    slope = float(min(rng.uniform(lim - 2.0, lim + 5.0), static - 1.0))
    d0 = float(rng.uniform(2.0, 3.0))
    f.add("ramp", start_m=(d0, 0.0), length_m=4.0, slope_deg=slope)
    v = float(rng.uniform(0.25, 0.4))
    ta = _arrival_s(v, d0 + float(rng.uniform(0.6, 1.0)))
    _steps(t, (0.0, v, 0.0), (ta, p.v_max_mps, 0.0))
    t["duration_s"] = round(ta + 4.0, 2)


def _side_turn(rng: np.random.Generator, t: Table, f: _Frame, p: VehicleParams) -> None:
    static = _roll_static_deg(p)
    side = 1.0 if rng.random() < 0.5 else -1.0  # +1: left side up, the uphill turn is a left turn
    v = float(rng.uniform(0.5, p.v_max_mps))
    w = float(rng.uniform(45.0, p.omega_max_dps))
    # the slope where this turn just reaches (v*omega)_ub, then a random factor around it
    slope = float(min(_slope_for_vw(p, v * math.radians(w)) * rng.uniform(0.9, 1.3), static - 0.5))
    d0 = float(rng.uniform(2.0, 3.0))
    f.add("side_slope", start_m=(d0, 0.0), length_m=8.0, slope_deg=side * slope, transition_m=1.0)
    tt = _arrival_s(v, d0 + float(rng.uniform(0.7, 1.5)))
    _steps(t, (0.0, v, 0.0), (tt, v, side * w), (tt + 1.2, v, 0.0))
    t["duration_s"] = round(tt + 3.0, 2)


def _slope_for_vw(p: VehicleParams, vw: float) -> float:
    """The side slope (deg) at which (v*omega)_ub equals ``vw`` (inverse of _vw_ub)."""
    lam = p.track_width_m / (2 * p.cg_height_m)
    # sin s - lam cos s = -vw / g  <=>  R sin(s - phi) = -vw / g
    r = math.hypot(1.0, lam)
    return math.degrees(math.atan(lam) - math.asin(min(1.0, vw / (G * r))))


def _nogo_side(rng: np.random.Generator, t: Table, f: _Frame, p: VehicleParams) -> None:
    static = _roll_static_deg(p)
    slope = float(rng.uniform(static + 0.5, static + 6.0)) * (1 if rng.random() < 0.5 else -1)
    d0 = float(rng.uniform(2.5, 3.5))
    f.add("side_slope", start_m=(d0, 0.0), length_m=5.0, slope_deg=slope, transition_m=1.2)
    v = float(rng.uniform(0.3, 0.8))
    _steps(t, (0.0, v, 0.0))
    t["duration_s"] = round(_arrival_s(v, d0 + 3.0), 2)


def _rock(
    rng: np.random.Generator, t: Table, f: _Frame, p: VehicleParams, side_slope: float = 0.0
) -> None:
    static = math.radians(_roll_static_deg(p) - abs(side_slope))
    need = p.track_width_m * math.tan(max(static, 0.05))
    height = float(np.clip(need * rng.uniform(0.85, 1.5), 0.05, 0.45))
    lat = p.track_width_m / 2 * (1 if rng.random() < 0.5 else -1)
    if side_slope:
        lat = math.copysign(lat, side_slope)  # on the uphill track: it adds to the slope
    d0 = float(rng.uniform(2.6, 3.6))
    f.add(
        "rock",
        center_m=(d0, lat + float(rng.uniform(-0.05, 0.05))),
        radius_m=float(rng.uniform(0.22, 0.35)),
        height_m=height,
    )
    v = float(rng.uniform(0.3, 0.7))
    _steps(t, (0.0, v, 0.0))
    t["duration_s"] = round(_arrival_s(v, d0 + 1.5), 2)


def _ditch(rng: np.random.Generator, t: Table, f: _Frame, p: VehicleParams) -> None:
    d0 = float(rng.uniform(2.5, 3.5))
    f.add(
        "ditch",
        start_m=(d0, 0.0),
        heading_deg=float(rng.uniform(-20, 20)),
        width_m=float(rng.uniform(0.9, 1.6)),
        depth_m=float(rng.uniform(0.3, 0.7)),
        wall_deg=float(rng.uniform(40, 65)),
    )
    v = float(rng.uniform(0.3, 0.8))
    _steps(t, (0.0, v, 0.0))
    t["duration_s"] = round(_arrival_s(v, d0 + 2.5), 2)


def _diagonal_turn(rng: np.random.Generator, t: Table, f: _Frame, p: VehicleParams) -> None:
    side = 1.0 if rng.random() < 0.5 else -1.0  # +1: falls to the front right, turn left
    static = _roll_static_deg(p)
    slope = float(rng.uniform(static + 2.0, static + 8.0))
    slope = min(slope, 28.0)
    d0 = float(rng.uniform(2.0, 3.0))
    f.add("ramp", start_m=(d0, 0.0), length_m=5.0, slope_deg=-slope, heading_deg=-45.0 * side)
    v = float(rng.uniform(0.4, 0.7))
    w = float(rng.uniform(30, 80))
    tt = _arrival_s(v, d0 + float(rng.uniform(0.8, 1.4)))
    _steps(t, (0.0, v, 0.0), (tt, v, side * w), (tt + 1.5, v, 0.0))
    t["duration_s"] = round(tt + 3.0, 2)


def _slope_and_rock(rng: np.random.Generator, t: Table, f: _Frame, p: VehicleParams) -> None:
    slope = float(rng.uniform(6.0, 12.0)) * (1 if rng.random() < 0.5 else -1)
    f.add("side_slope", start_m=(1.5, 0.0), length_m=8.0, slope_deg=slope, transition_m=1.0)
    _rock(rng, t, f, p, side_slope=slope)


_HAZARDS: dict[str, Callable[[np.random.Generator, Table, _Frame, VehicleParams], None]] = {
    "descent-brake": _descent_brake,
    "climb-accel": _climb_accel,
    "side-slope-turn": _side_turn,
    "side-slope-nogo": _nogo_side,
    "rock": _rock,
    "ditch": _ditch,
    "diagonal-turn": _diagonal_turn,
    "slope-and-rock": _slope_and_rock,
}


def _hazardous(rng: np.random.Generator, seed: int, i: int) -> Table:
    kinds = list(_HAZARDS)
    kind = kinds[int(rng.integers(0, len(kinds)))]
    h = float(rng.uniform(0.40, 0.90))
    t = _base(rng, f"hazardous-{seed}-{i:03d}-{kind}", seed, h, 10.0)
    f = _Frame(t)
    _HAZARDS[kind](rng, t, f, VehicleParams(cg_height_m=h))
    _roughness(rng, f)
    return t


# --- benign members ---


def _benign(rng: np.random.Generator, seed: int, i: int) -> Table:
    h = float(rng.uniform(0.25, 0.80))
    t = _base(rng, f"benign-{seed}-{i:03d}", seed, h, float(rng.uniform(8.0, 12.0)))
    f = _Frame(t)
    for _ in range(int(rng.integers(1, 4))):
        radius = float(rng.uniform(2.0, 3.5))
        max_slope = math.radians(float(rng.uniform(2.0, 5.0)))
        height = max_slope * 2 * radius / math.pi  # a cosine bell's steepest slope is h*pi/2R
        f.add(
            "bump",
            center_m=(float(rng.uniform(1.5, 8.0)), float(rng.uniform(-3.0, 3.0))),
            radius_m=radius,
            height_m=height * (1 if rng.random() < 0.7 else -1),
        )
    _roughness(rng, f)
    v = float(rng.uniform(0.3, 0.86))
    steps: list[tuple[float, float, float]] = [(0.0, v, 0.0)]
    tt = 0.0
    while tt < t["duration_s"] - 2.0:
        tt += float(rng.uniform(1.5, 3.0))
        v = float(rng.uniform(0.3, 0.86))
        steps.append((tt, v, float(rng.uniform(-1.0, 1.0)) * _benign_turn_cap_dps(v)))
    _steps(t, *steps)
    return t


# The fixed camera sees the ground only along its line, about +-0.42 m wide ~1.05 m ahead. On
# an arc of radius R that line sweeps the ring of radii >= sqrt((R - 0.42)^2 + 1.05^2) about the
# turn's centre, while the inner track runs on R - W/2 = R - 0.24: it lies in ground the line
# has swept only for R >= ~3.4 m. A tighter benign turn drives the inner track onto ground no
# fixed laser can have seen, where stopping (or a crawl) is the only safe answer, so it would
# measure the camera's geometry, not over-restriction. Benign turns therefore keep R >= 3.5 m.
BENIGN_MIN_TURN_RADIUS_M = 3.5
_BENIGN_MAX_TURN_DPS = 20.0


def _benign_turn_cap_dps(v_mps: float) -> float:
    """The largest benign turn rate at ``v_mps``: the radius stays >= BENIGN_MIN_TURN_RADIUS_M."""
    return min(_BENIGN_MAX_TURN_DPS, math.degrees(v_mps / BENIGN_MIN_TURN_RADIUS_M))
