"""Choosing the (at most 8) samples of a terrain packet from the predicted corridor.

The supervisor treats every sample as a constraint at its distance, so the selection keeps, in
this order (docs/terrain.md explains why this never drops the binding one):

1. CURRENT (always; slot 0);
2. the nearest stop sample in the direction of travel, of any stop class (static no-go, Table 2
   absolute / must-decelerate / potential CCW, Table 3 C1 / C2; reversing adds potential CW,
   where braking in reverse is impossible): the vehicle must stop before it, so nothing farther
   is ever reached;
3. among the reachable samples (up to that stop and the first unknown pose): the nearest
   potential-CW (hold) sample and the extreme of each bound: max a_lb, min a_ub, and the
   tightest omega bounds of eq 29 at each sample's distance (max omega_lb, min omega_ub);
4. the other direction's nearest stop and its least-margin reachable sample;
5. the nearest sample of every other stop class (dominated by 2; kept for the console);
6. the remaining reachable samples by static margin, local minima of the margin profile first.

Duplicates are removed. Items 1-3 are at most 7 samples, so they always fit.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vehicle.params import G, VehicleParams
from vehicle.prediction import MAX_SAMPLES, SampleFlag, TerrainSample

FloatArray = NDArray[np.float64]


class _Side:
    """One direction's candidates (positions into the known arrays), nearest first."""

    def __init__(self, pos: list[int], dist: list[float], reach_m: float, cols: _Cols) -> None:
        self.pos = sorted(pos, key=lambda i: abs(dist[i]))
        self.cols = cols
        self.first_stop = next((i for i in self.pos if cols.stop[i]), None)
        limit = reach_m if self.first_stop is None else min(reach_m, abs(dist[self.first_stop]))
        self.reachable = [i for i in self.pos if abs(dist[i]) <= limit + 1e-9]

    def binding(self) -> list[int]:
        c = self.cols
        out = [] if self.first_stop is None else [self.first_stop]
        r = self.reachable
        if r:
            hold = next((i for i in r if c.hold[i]), None)
            if hold is not None:
                out.append(hold)
            out.append(max(r, key=lambda i: c.a_lb[i]))
            out.append(min(r, key=lambda i: c.a_ub[i]))
            out.append(max(r, key=lambda i: c.w_lb[i]))
            out.append(min(r, key=lambda i: c.w_ub[i]))
        return out

    def summary(self) -> list[int]:
        out = [] if self.first_stop is None else [self.first_stop]
        if self.reachable:
            out.append(min(self.reachable, key=lambda i: self.cols.margin[i]))
        return out

    def class_nearest(self) -> list[int]:
        out = []
        for mask in self.cols.classes:
            hit = next((i for i in self.pos if mask[i]), None)
            if hit is not None:
                out.append(hit)
        return out

    def by_margin(self) -> list[int]:
        m = self.cols.margin
        r = self.reachable
        local = set()
        for k, i in enumerate(r):
            left = m[r[k - 1]] if k > 0 else math.inf
            right = m[r[k + 1]] if k + 1 < len(r) else math.inf
            if m[i] <= left and m[i] <= right:
                local.add(i)
        return sorted(r, key=lambda i: (i not in local, m[i]))


class _Cols:
    """Bounds and classes of every known sample as Python lists, computed in one loop.

    For a few dozen samples plain float arithmetic beats a numpy call per quantity. The algebra
    is that of mas.terrain.bounds_vec (eq 26, 28, 29 with the reverse fix, Table 2 / 3 first
    match), which tests/terrain check against vehicle.stability.
    """

    def __init__(
        self,
        p: VehicleParams,
        roll: list[float],
        pitch: list[float],
        dist: list[float],
        v_mps: float,
    ) -> None:
        a_c, w_max = p.a_c_mps2, p.omega_max_rad_s
        lp = p.track_length_m / (2.0 * p.cg_height_m)
        lr = (p.track_width_m / 2.0) / p.cg_height_m
        v = abs(v_mps)
        two_ac = 2.0 * a_c
        cols: tuple[list[Any], ...] = tuple([] for _ in range(14))
        (a_lbs, a_ubs, w_lbs, w_ubs, margins, stops, holds) = cols[:7]
        (nogos, absolutes, musts, ccws, c1s, c2s, backs) = cols[7:]
        for r, pt, d in zip(roll, pitch, dist, strict=True):
            cp = math.cos(pt)
            kx = -math.sin(pt)
            ky = math.sin(r) * cp
            kz = math.cos(r) * cp
            a_lb = -G * (lp * kz + kx)
            a_ub = G * (lp * kz - kx)
            vw_lb = -G * (ky + lr * kz)
            vw_ub = -G * (ky - lr * kz)
            back = d < 0
            reach = math.sqrt(v * v + two_ac * abs(d))
            s = min(reach, p.v_rev_max_mps if back else p.v_max_mps)
            w_lb, w_ub = (-vw_ub / s, -vw_lb / s) if back else (vw_lb / s, vw_ub / s)
            absolute = a_ub < -a_c or a_lb > a_c
            must = a_ub < 0 and not absolute
            hold = a_c > a_ub >= 0 and not absolute
            ccw = a_lb > -a_c and a_ub >= a_c and not absolute
            c1 = w_ub < -w_max
            c2 = w_lb > w_max and not c1
            nogo = a_ub < 0 or a_lb > 0 or vw_ub < 0 or vw_lb > 0
            a_lbs.append(a_lb)
            a_ubs.append(a_ub)
            w_lbs.append(w_lb)
            w_ubs.append(w_ub)
            margins.append(min(a_ub, -a_lb, vw_ub, -vw_lb) / G)
            # reversing brakes with a > 0: where a_ub < a_c it cannot stop, so it is a stop too
            stops.append(nogo or absolute or must or ccw or c1 or c2 or (back and hold))
            holds.append(hold)
            nogos.append(nogo)
            absolutes.append(absolute)
            musts.append(must)
            ccws.append(ccw)
            c1s.append(c1)
            c2s.append(c2)
            backs.append(back)
        self.a_lb, self.a_ub, self.w_lb, self.w_ub = a_lbs, a_ubs, w_lbs, w_ubs
        self.margin, self.stop, self.hold = margins, stops, holds
        self.classes: list[list[bool]] = [nogos, absolutes, musts, ccws, c1s, c2s]


def select_samples(
    p: VehicleParams,
    current: TerrainSample,
    distance_m: FloatArray,
    roll_rad: FloatArray,
    *,
    pitch_rad: FloatArray,
    flags: NDArray[np.int64],
    v_mps: float,
    reverse: bool,
    reach_ahead_m: float,
    reach_behind_m: float,
    max_samples: int = MAX_SAMPLES,
) -> tuple[TerrainSample, ...]:
    """The packet's samples: CURRENT first, then the chosen corridor samples by distance."""
    known = np.flatnonzero(
        np.isfinite(roll_rad) & np.isfinite(pitch_rad) & np.isfinite(distance_m) & (distance_m != 0)
    )
    if known.size == 0:
        return (current,)
    dist: list[float] = distance_m[known].tolist()
    rolls: list[float] = roll_rad[known].tolist()
    pitches: list[float] = pitch_rad[known].tolist()
    cols = _Cols(p, rolls, pitches, dist, v_mps)
    ahead = _Side([i for i, d in enumerate(dist) if d > 0], dist, reach_ahead_m, cols)
    behind = _Side([i for i, d in enumerate(dist) if d < 0], dist, reach_behind_m, cols)
    active, other = (behind, ahead) if reverse else (ahead, behind)
    chosen: list[int] = []
    room = max_samples - 1
    for group in (
        active.binding,
        other.summary,
        active.class_nearest,
        other.class_nearest,
        active.by_margin,
        other.by_margin,
    ):
        if len(chosen) >= room:
            break
        for i in group():
            if i not in chosen:
                chosen.append(i)
    picked = sorted(chosen[:room], key=lambda i: dist[i])
    fl = flags[known].tolist()
    return (
        current,
        *(TerrainSample(dist[i], rolls[i], pitches[i], SampleFlag(fl[i])) for i in picked),
    )
