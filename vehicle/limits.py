# ruff: noqa: PLR1730  (the hot loop uses conditionals: they beat min()/max() calls here)
"""Turnover-free velocity limits from a terrain prediction: the shared safety envelope.

The RCS supervisor (``full`` mode) and the MAS robot-side envelope run this same code, so the two
layers agree. Given the vehicle (with its live CG height), the MAS's :class:`TerrainPrediction`,
the current motion and the options, :func:`envelope` returns the allowed v range, omega range and
acceleration range, each with the reason it is what it is.

What it does beyond the paper (DESIGN.md §3):

- every sample along the corridor is a constraint at its distance, not only the one at D_tr; the
  current attitude (inclinometer) is a sample at distance 0;
- a no-go sample (Table 2 "stop", Table 3 C1/C2, or statically unstable: standing still is outside
  a bound) caps v at the speed that still stops ``stop_margin_m`` before it, braking no harder
  than the pitch bound of the terrain in between allows, with ``latency_s`` (2 T_s by default:
  the decision holds for a cycle and the MAS applies it within the next);
- Table 2 "potential CW" (a_ub < a_c) near the vehicle: no acceleration at a_c; v_d = the current v
  plus what the margined a_ub allows over one latency (the ramp is bounded by a_ub too), so a
  slow-down on such a slope is not locked in for good;
- turning on a slope changes the attitude even in place: the heading change one latency of
  turning can reach must not make the current footprint's plane statically unstable (the pivot
  rule; moving, the corridor's arc samples also cover it);
- omega bounds from eq 29 per sample with s(d) = min(sqrt(v'^2 + 2 a_c d), v_limit), where v' is
  the speed after one latency of full acceleration (so s > 0 even from standstill);
- reverse: BEHIND samples, braking is a > 0 (a_ub bounds it), omega interval flipped, and the
  reverse speed capped unless the terrain behind is known;
- terrain never sensed: stop before it (v <= v_stop(d_unknown - margin)); unknown or stale
  terrain: crawl; a prediction of age t has its distances shortened by the distance driven since;
- every bound shrunk by ``margin_g`` (units of g); a broken timing budget stretches the latency.

Pure and allocation-light: one call is a few tens of microseconds (bench/supervisor_bench.py).
"""

from __future__ import annotations

import math
import operator
from dataclasses import dataclass, field
from enum import StrEnum
from typing import NamedTuple

from vehicle.params import G, VehicleParams
from vehicle.prediction import SampleFlag, TerrainPrediction, TerrainSample, TerrainStatus
from vehicle.stability import PitchCase, RollRegion, classify_pitch, classify_roll

_EPS_V = 1e-3  # m/s: below this the vehicle counts as standing still


@dataclass(frozen=True)
class LimitOptions:
    """Tunable safety settings of the envelope (the ``[supervisor]`` config section extends this)."""

    margin_g: float = field(
        default=0.05,
        metadata={"ge": 0, "le": 1, "help": "safety margin on every bound, in units of g"},
    )
    latency_s: float = field(
        default=0.2,
        metadata={
            "gt": 0,
            "le": 2,
            "help": "estimate to command in effect: the decision holds one cycle and the MAS "
            "applies it within the next (2 T_s)",
        },
    )
    crawl_mps: float = field(
        default=0.15,
        metadata={"ge": 0, "le": 2, "help": "speed cap while the terrain is unknown or stale"},
    )
    reverse_cap_mps: float = field(
        default=0.15,
        metadata={
            "ge": 0,
            "le": 2,
            "help": "reverse speed cap where the terrain behind is unknown",
        },
    )
    stop_margin_m: float = field(
        default=0.10,
        metadata={"ge": 0, "le": 5, "help": "stop this far before a no-go sample (d_safe)"},
    )
    unknown_margin_m: float = field(
        default=0.10,
        metadata={"ge": 0, "le": 5, "help": "stop this far before unsensed terrain (d_margin)"},
    )
    stale_after_s: float = field(
        default=0.35,
        metadata={"gt": 0, "le": 10, "help": "a prediction older than this is stale: crawl"},
    )
    degrade_factor: float = field(
        default=2.0,
        metadata={
            "ge": 1,
            "le": 10,
            "help": "latency multiplier while the timing budget is broken",
        },
    )
    min_brake_mps2: float = field(
        default=0.2,
        metadata={
            "gt": 0,
            "le": 20,
            "help": "braking always allowed, even where pitch forbids a_c",
        },
    )


class MotionState(NamedTuple):
    """What the envelope needs to know about the vehicle now.

    (The value types of this module are NamedTuples: immutable and ten times cheaper to build
    than frozen dataclasses, which matters on the supervisor's 100 us budget.)
    """

    v_mps: float = 0.0  # measured translational speed, negative = reversing
    roll_rad: float = 0.0  # current attitude (inclinometer, compensated), left side up > 0
    pitch_rad: float = 0.0  # nose down > 0
    v_intended_mps: float = 0.0  # the operator's request: its sign says which way we go next
    terrain_age_s: float = 0.0  # age of the prediction (MAS acquisition + link + waiting)
    budget_s: float = 0.0  # measured T_a + round trip (eq 1), used when degraded
    degraded: bool = False  # the timing budget has been broken repeatedly


class Constraint(StrEnum):
    """Which rule set a limit."""

    FREE = "free"  # only the vehicle's own v_max / omega_max / a_c
    HAZARD = "hazard"  # stop before a no-go sample
    HOLD = "hold"  # Table 2 potential CW nearby: no acceleration at a_c
    PIVOT = "pivot"  # turning further on this slope would make the footprint statically unstable
    ROLL = "roll"  # eq 29 / Table 3 omega bound of a sample
    UNKNOWN = "unknown_terrain"  # stop before terrain never sensed
    CRAWL = "crawl"  # prediction unknown or stale
    REVERSE_CAP = "reverse_cap"  # terrain behind not known
    TERRAIN_FAULT = "terrain_fault"  # the MAS reports a sensor fault, or no prediction at all


class Reason(NamedTuple):
    """Why a limit has its value: the rule, and the terrain sample it came from (if any)."""

    constraint: Constraint
    sample: TerrainSample | None = None
    distance_m: float | None = None  # the sample's distance after the age shift
    pitch_case: PitchCase | None = None
    roll_region: RollRegion | None = None
    nogo: str = ""  # for HAZARD: "table2", "table3" or "static"

    def describe(self) -> str:
        """One line for the console and the log, e.g. ``hazard(static) potential_cw/C1 at 0.85 m [REMEMBERED]``."""
        text = self.constraint.value
        if self.nogo:
            text += f"({self.nogo})"
        if self.pitch_case is not None and self.roll_region is not None:
            text += f" {self.pitch_case.value}/{self.roll_region.value}"
        if self.distance_m is not None:
            text += f" at {self.distance_m:.2f} m"
        if self.sample is not None and self.sample.flags:
            text += f" [{_flag_names(self.sample.flags)}]"
        return text


def _flag_names(flags: SampleFlag) -> str:
    return "|".join(f.name for f in SampleFlag if f and f in flags and f.name)


_FREE = Reason(Constraint.FREE)


class Limits(NamedTuple):
    """The turnover-free command set for this cycle.

    v in [v_lb, v_ub] (v_ub >= 0 is the paper's v_d, v_lb <= 0 the reverse limit); omega in
    [omega_lb, omega_ub] for the direction being driven; dv/dt in [accel_lb, accel_ub].
    """

    v_lb_mps: float
    v_ub_mps: float
    omega_lb_rad_s: float
    omega_ub_rad_s: float
    accel_lb_mps2: float
    accel_ub_mps2: float
    v_reason: Reason = _FREE
    v_rev_reason: Reason = _FREE
    omega_lb_reason: Reason = _FREE
    omega_ub_reason: Reason = _FREE


def stop_speed(distance_m: float, brake_mps2: float, latency_s: float) -> float:
    """The highest speed that still stops within ``distance_m``: v*T + v^2 / (2 a) <= d."""
    if distance_m <= 0.0:
        return 0.0
    at = brake_mps2 * latency_s
    return -at + math.sqrt(at * at + 2.0 * brake_mps2 * distance_m)


def effective_latency(opts: LimitOptions, state: MotionState) -> float:
    """``latency_s`` normally; stretched to cover the measured budget when broken (DESIGN.md §5)."""
    if not state.degraded:
        return opts.latency_s
    return opts.degrade_factor * max(opts.latency_s, state.budget_s)


# A sample in a pass: (distance along travel after the age shift, roll, pitch, the MAS sample or
# None for the measured attitude). Plain tuples: this loop is the supervisor's hot path.
_Item = tuple[float, float, float, TerrainSample | None]
# A binding constraint, recorded cheaply and turned into a Reason once at the end: the rule, the
# item, its distance, and its margined travel-frame bounds (a_lb, a_ub, omega_lb, omega_ub) from
# which the Table 2 case and Table 3 region are classified only when reported.
_Why = tuple[Constraint, _Item | None, float | None, tuple[float, float, float, float] | None, str]
_NOT: _Why = (Constraint.FREE, None, None, None, "")
# Enum members cached as module constants: class attribute lookup on an Enum costs ~0.2 us.
_C_HAZARD, _C_HOLD, _C_ROLL = Constraint.HAZARD, Constraint.HOLD, Constraint.ROLL
_C_REVERSE_CAP, _C_UNKNOWN = Constraint.REVERSE_CAP, Constraint.UNKNOWN
_OK, _FAULT = TerrainStatus.OK, TerrainStatus.FAULT


class _Pass:
    """Per-direction evaluation of the samples: the caps and intervals it finds."""

    __slots__ = ("a_hi", "a_lo", "cap", "cap_why", "w_lb", "w_lb_why", "w_ub", "w_ub_why")

    def __init__(self, cap: float, w_max: float) -> None:
        self.cap = cap
        self.cap_why: _Why = _NOT
        self.w_lb = -w_max
        self.w_ub = w_max
        self.w_lb_why: _Why = _NOT
        self.w_ub_why: _Why = _NOT
        self.a_lo = -math.inf  # tightest along-travel acceleration bounds nearby
        self.a_hi = math.inf


def _run_pass(
    p: VehicleParams,
    opts: LimitOptions,
    items: list[_Item],
    *,
    reverse: bool,
    v_abs: float,
    latency: float,
    limit_speed: float,
    known_m: float,
    floor_mps: float,
) -> _Pass:
    """Walk the samples of one direction nearest first (distances are along travel, >= 0).

    Table 2 and Table 3 are applied inline with plain comparisons, in the first-match order of
    vehicle.stability.classify_pitch / classify_roll (on travel-frame bounds: reversing mirrors
    the acceleration axis), because this loop is the supervisor's hot path.
    """
    a_c = p.a_c_mps2
    w_max = math.radians(p.omega_max_dps)
    m = opts.margin_g * G
    lp = G * p.track_length_m / (2.0 * p.cg_height_m)
    lr = G * p.track_width_m / (2.0 * p.cg_height_m)
    v_lat = v_abs + a_c * latency  # the fastest we can be once this command takes effect
    v_lat2 = v_lat * v_lat
    t2 = 2.0 * latency
    d_near = v_abs * t2 + 0.5 * a_c * t2 * t2  # reachable within latency plus one more cycle
    min_brake = opts.min_brake_mps2
    # locals, not attributes, in the loop: this is the hot path
    cap_v, cap_why = limit_speed, _NOT
    lb, lb_why, ub, ub_why = -w_max, _NOT, w_max, _NOT
    a_lo, a_hi = -math.inf, math.inf
    brake = a_c  # hardest braking the terrain so far allows
    prev_d = 0.0
    sin, cos, sqrt = math.sin, math.cos, math.sqrt
    for item in items:
        d, roll, pitch, _ = item
        sp, cp = sin(pitch), cos(pitch)
        kz = cos(roll) * cp
        gky = G * sin(roll) * cp
        if reverse:  # travel-frame acceleration is -a: braking is a > 0, bounded by a_ub
            lo = -(G * sp + lp * kz - m)
            hi = -(G * sp - lp * kz + m)
            s = sqrt(v_lat2 + 2.0 * a_c * d)
            if s > limit_speed:
                s = limit_speed
            w_lb = (gky - lr * kz + m) / s  # eq 28 shrunk, flipped for v < 0 (DESIGN.md §3)
            w_ub = (gky + lr * kz - m) / s
        else:
            lo = G * sp - lp * kz + m  # eq 26 with k_Xb = -sin(pitch), shrunk by the margin
            hi = G * sp + lp * kz - m
            s = sqrt(v_lat2 + 2.0 * a_c * d)
            if s > limit_speed:
                s = limit_speed
            w_lb = (-gky - lr * kz + m) / s  # eq 28 shrunk, over s(d) as in eq 29
            w_ub = (-gky + lr * kz - m) / s
        # statically unstable: standing still (a = 0, v*omega = 0) is already outside a bound
        static = hi < 0.0 or lo > 0.0 or w_ub < 0.0 or w_lb > 0.0
        pitch_stop = hi >= a_c and lo > -a_c  # Table 2 potential CCW (absolute is static)
        nogo = static or pitch_stop or w_ub < -w_max or w_lb > w_max
        # What the terrain we may be on (or on the way onto) before the next correction allows
        # this cycle. A no-go sample counts only once we stand on it: ahead, we stop before it,
        # and braking no harder than the terrain before it allows is what its cap assumes.
        near = d <= 0.0 if nogo else prev_d <= d_near
        if near:
            if lo > a_lo:
                a_lo = lo
            if hi < a_hi:
                a_hi = hi
        if nogo:
            kind = "static" if static else ("table2" if pitch_stop else "table3")
            cap = stop_speed(d - opts.stop_margin_m, brake, latency)
            if cap < cap_v:
                cap_v = cap
                cap_why = (_C_HAZARD, item, d, (lo, hi, w_lb, w_ub), kind)
            break  # terrain beyond a no-go sample is unreachable
        if -lo < brake:
            brake = -lo if -lo > min_brake else min_brake
        if near and hi < a_c:  # Table 2 potential CW: accelerate no harder than a_ub allows
            hold = v_abs + hi * latency  # hi > 0 here: hi < 0 is statically unstable (no-go)
            if hold < cap_v:
                cap_v = hold
                cap_why = (_C_HOLD, item, d, (lo, hi, w_lb, w_ub), "")
        if w_lb > lb:
            lb = w_lb
            lb_why = (_C_ROLL, item, d, (lo, hi, w_lb, w_ub), "")
        if w_ub < ub:
            ub = w_ub
            ub_why = (_C_ROLL, item, d, (lo, hi, w_lb, w_ub), "")
        prev_d = d
    # Stop before unknown terrain, braking as hard as the known terrain allows. ``floor_mps``
    # (reverse only) stays allowed however little is known.
    cap = stop_speed(known_m - opts.unknown_margin_m, brake, latency)
    if cap < floor_mps:
        if floor_mps < cap_v:
            cap_v = floor_mps
            cap_why = (_C_REVERSE_CAP, None, known_m, None, "")
    elif cap < cap_v:
        cap_v = cap
        cap_why = (_C_UNKNOWN, None, known_m, None, "")
    res = _Pass(cap_v, w_max)
    res.cap_why = cap_why
    res.w_lb, res.w_lb_why, res.w_ub, res.w_ub_why = lb, lb_why, ub, ub_why
    res.a_lo, res.a_hi = a_lo, a_hi
    return res


def _reason(why: _Why, p: VehicleParams) -> Reason:
    if why is _NOT:
        return _FREE
    constraint, item, d, bounds, nogo = why
    sample = None
    if item is not None:
        sample = item[3]
        if sample is None:  # the measured attitude
            sample = TerrainSample(0.0, item[1], item[2], SampleFlag.CURRENT)
    case = region = None
    if bounds is not None:
        lo, hi, w_lb, w_ub = bounds
        case = classify_pitch(lo, hi, p.a_c_mps2)[0]
        region = classify_roll(w_lb, w_ub, p.omega_max_rad_s)
    return Reason(constraint, sample, d, case, region, nogo)


_BEHIND = int(SampleFlag.BEHIND)


def envelope(
    p: VehicleParams,
    terrain: TerrainPrediction | None,
    state: MotionState,
    opts: LimitOptions,
) -> Limits:
    """The ``full``-mode limits: the paper plus every fix of DESIGN.md §3 (see the module doc)."""
    w_max = p.omega_max_rad_s
    a_c = p.a_c_mps2
    if terrain is None or terrain.status is _FAULT:
        fault = Reason(Constraint.TERRAIN_FAULT)
        return Limits(0.0, 0.0, -w_max, w_max, -a_c, a_c, fault, fault)
    latency = effective_latency(opts, state)
    v = state.v_mps
    age = max(0.0, state.terrain_age_s)
    drift = 0.5 * a_c * age * age  # the most extra distance an unseen acceleration adds
    shift_fwd = max(0.0, v) * age + drift
    shift_rev = max(0.0, -v) * age + drift
    half_track = 0.5 * p.track_length_m
    now: _Item = (0.0, state.roll_rad, state.pitch_rad, None)
    fwd: list[_Item] = [now]
    rev: list[_Item] = [now]
    for s in terrain.samples:
        dist = s.distance_m
        if dist < 0.0 or int(s.flags) & _BEHIND:
            d = abs(dist) - shift_rev
            if d >= -half_track:  # still under or behind us on the reverse path
                rev.append((d if d > 0.0 else 0.0, s.roll_rad, s.pitch_rad, s))
        else:
            d = dist - shift_fwd
            if d >= -half_track:  # not yet fully passed
                fwd.append((d if d > 0.0 else 0.0, s.roll_rad, s.pitch_rad, s))
    fwd.sort(key=_dist)
    rev.sort(key=_dist)
    f = _run_pass(
        p,
        opts,
        fwd,
        reverse=False,
        v_abs=max(0.0, v),
        latency=latency,
        limit_speed=p.v_max_mps,
        known_m=terrain.unknown_distance_m - shift_fwd,
        floor_mps=0.0,
    )
    # Reversing at the cap needs no knowledge of the terrain behind (it was just driven over);
    # faster needs the known stretch to cover the stopping distance.
    r = _run_pass(
        p,
        opts,
        rev,
        reverse=True,
        v_abs=max(0.0, -v),
        latency=latency,
        limit_speed=p.v_rev_max_mps,
        known_m=terrain.known_behind_m - shift_rev,
        floor_mps=min(opts.reverse_cap_mps, p.v_rev_max_mps),
    )
    if terrain.status is not _OK or age > opts.stale_after_s:
        crawl: _Why = (Constraint.CRAWL, None, None, None, "")
        if opts.crawl_mps < f.cap:
            f.cap, f.cap_why = opts.crawl_mps, crawl
        if opts.crawl_mps < r.cap:
            r.cap, r.cap_why = opts.crawl_mps, crawl
    # Omega: the interval of the direction driven; both while the direction changes.
    intended = state.v_intended_mps
    w_lb, w_ub = -w_max, w_max
    lb_why = ub_why = _NOT
    for pas, on in (
        (f, intended >= -_EPS_V or v > _EPS_V),
        (r, intended < -_EPS_V or v < -_EPS_V),
    ):
        if on:
            if pas.w_lb > w_lb:
                w_lb, lb_why = pas.w_lb, pas.w_lb_why
            if pas.w_ub < w_ub:
                w_ub, ub_why = pas.w_ub, pas.w_ub_why
    piv_lb, piv_ub = pivot_limits(p, opts, state.roll_rad, state.pitch_rad, latency)
    if piv_ub < w_ub:
        w_ub, ub_why = piv_ub, (Constraint.PIVOT, now, 0.0, None, "")
    if piv_lb > w_lb:
        w_lb, lb_why = piv_lb, (Constraint.PIVOT, now, 0.0, None, "")
    # dv/dt allowed this cycle by the terrain underfoot (body frame), with braking always
    # possible so that a stop is never refused.
    if v < -_EPS_V or (v <= _EPS_V and intended < -_EPS_V):
        acc_lb = min(max(-a_c, -r.a_hi), 0.0)
        acc_ub = max(min(a_c, -r.a_lo), opts.min_brake_mps2)
    else:
        acc_lb = min(max(-a_c, f.a_lo), -opts.min_brake_mps2)
        acc_ub = max(min(a_c, f.a_hi), 0.0)
    return Limits(
        -max(0.0, r.cap),
        max(0.0, f.cap),
        w_lb,
        w_ub,
        acc_lb,
        acc_ub,
        _reason(f.cap_why, p),
        _reason(r.cap_why, p),
        _reason(lb_why, p),
        _reason(ub_why, p),
    )


# the sort key: an item's distance (C-level, no Python call per item; sort() stays stable)
_dist = operator.itemgetter(0)


_PIVOT_STEP_RAD = math.radians(1.0)


def _excess(x: float, y: float, ax: float, ay: float) -> float:
    """How far (kx, ky) lies outside the stable rectangle |kx| <= ax, |ky| <= ay."""
    ex = abs(x) - ax
    ey = abs(y) - ay
    return ex if ex > ey else ey


def pivot_limits(
    p: VehicleParams, opts: LimitOptions, roll_rad: float, pitch_rad: float, latency_s: float
) -> tuple[float, float]:
    """(omega_lb, omega_ub) that keep the attitude statically stable while the heading turns.

    On a plane the footprint's up vector in {B}, k = (k_X, k_Y, k_Z), keeps k_Z as the vehicle
    turns about Z_b, and its horizontal part (k_X, k_Y) turns the other way: a left turn by psi
    gives (k_X cos psi + k_Y sin psi, -k_X sin psi + k_Y cos psi). Standing still is statically
    stable (with the margin) while |k_X| <= L/(2h) k_Z - margin and |k_Y| <= W/(2h) k_Z - margin
    (eq 25/27 at a = 0, v*omega = 0). One latency of turning at omega sweeps omega*T, so omega is
    limited to the safe sweep over T in each direction: on a side slope turning either way
    lowers the roll (no limit); across a diagonal slope, turning toward the fall line's normal
    raises it. Where the current attitude is already outside (the margin has been eaten into),
    only turning that brings it back is allowed, at any rate.
    """
    w_max = p.omega_max_rad_s
    mu = opts.margin_g
    kx = -math.sin(pitch_rad)
    ky = math.sin(roll_rad) * math.cos(pitch_rad)
    kz = math.cos(roll_rad) * math.cos(pitch_rad)
    ax = p.track_length_m / (2.0 * p.cg_height_m) * kz - mu
    ay = p.track_width_m / (2.0 * p.cg_height_m) * kz - mu
    rho2 = kx * kx + ky * ky
    if ax <= 0.0 or ay <= 0.0:
        return -w_max, w_max  # no heading is stable: the v rules stop the vehicle
    if abs(kx) > ax or abs(ky) > ay:
        now = _excess(kx, ky, ax, ay)
        c, s = math.cos(_PIVOT_STEP_RAD), math.sin(_PIVOT_STEP_RAD)
        left = _excess(kx * c + ky * s, -kx * s + ky * c, ax, ay)
        right = _excess(kx * c - ky * s, kx * s + ky * c, ax, ay)
        return (-w_max if right < now else 0.0), (w_max if left < now else 0.0)
    r = ax if ax < ay else ay
    if rho2 <= r * r:  # no heading is unstable: the common case, no sweep
        return -w_max, w_max
    sweep = w_max * latency_s
    n = int(sweep / _PIVOT_STEP_RAD) + 1
    limits = []
    for sign in (1.0, -1.0):  # left (omega > 0), then right
        safe = sweep
        for k in range(1, n + 1):
            psi = sign * k * _PIVOT_STEP_RAD
            c, s = math.cos(psi), math.sin(psi)
            x = kx * c + ky * s
            y = -kx * s + ky * c
            if abs(x) > ax or abs(y) > ay:
                safe = (k - 1) * _PIVOT_STEP_RAD
                break
        limits.append(min(w_max, safe / latency_s))
    return -limits[1], limits[0]
