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

import numpy as np
from numpy.typing import NDArray

from mas.terrain.bounds_vec import bounds_arrays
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
    """Bounds and classes of every known sample as Python lists (a few dozen entries: list
    arithmetic beats a numpy call per quantity here). The algebra is bounds_vec's."""

    def __init__(
        self,
        p: VehicleParams,
        roll: FloatArray,
        pitch: FloatArray,
        dist: FloatArray,
        v_mps: float,
    ) -> None:
        back = dist < 0
        b = bounds_arrays(p, roll, pitch, np.where(back, -abs(v_mps), abs(v_mps)), np.abs(dist))
        self.a_lb: list[float] = b.a_lb.tolist()
        self.a_ub: list[float] = b.a_ub.tolist()
        self.vw_lb: list[float] = b.vw_lb.tolist()
        self.vw_ub: list[float] = b.vw_ub.tolist()
        self.w_lb: list[float] = b.omega_lb.tolist()
        self.w_ub: list[float] = b.omega_ub.tolist()
        self.back: list[bool] = back.tolist()
        self._p = p
        a_c, w_max = p.a_c_mps2, p.omega_max_rad_s
        self.margin = [
            min(u, -lo, vu, -vl) / G
            for u, lo, vu, vl in zip(self.a_ub, self.a_lb, self.vw_ub, self.vw_lb, strict=True)
        ]
        # Table 2 / 3 first-match classes, as bounds_vec.stop_classes
        self.absolute = [u < -a_c or lo > a_c for u, lo in zip(self.a_ub, self.a_lb, strict=True)]
        self.must = [u < 0 and not ab for u, ab in zip(self.a_ub, self.absolute, strict=True)]
        self.hold = [
            a_c > u >= 0 and not ab for u, ab in zip(self.a_ub, self.absolute, strict=True)
        ]
        self.ccw = [
            lo > -a_c and u >= a_c and not ab
            for u, lo, ab in zip(self.a_ub, self.a_lb, self.absolute, strict=True)
        ]
        self.c1 = [wu < -w_max for wu in self.w_ub]
        self.c2 = [wl > w_max and wu >= -w_max for wl, wu in zip(self.w_lb, self.w_ub, strict=True)]
        self.nogo = [
            u < 0 or lo > 0 or vu < 0 or vl > 0
            for u, lo, vu, vl in zip(self.a_ub, self.a_lb, self.vw_ub, self.vw_lb, strict=True)
        ]
        self.stop = [
            ng or ab or mu or cc or x1 or x2 or (bk and ho)  # reversing cannot brake on hold
            for ng, ab, mu, cc, x1, x2, bk, ho in zip(
                self.nogo,
                self.absolute,
                self.must,
                self.ccw,
                self.c1,
                self.c2,
                self.back,
                self.hold,
                strict=True,
            )
        ]

    @property
    def classes(self) -> list[list[bool]]:
        return [self.nogo, self.absolute, self.must, self.ccw, self.c1, self.c2]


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
    d_arr = distance_m[known]
    cols = _Cols(p, roll_rad[known], pitch_rad[known], d_arr, v_mps)
    dist: list[float] = d_arr.tolist()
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
    rolls = roll_rad[known].tolist()
    pitches = pitch_rad[known].tolist()
    fl = flags[known].tolist()
    return (
        current,
        *(TerrainSample(dist[i], rolls[i], pitches[i], SampleFlag(fl[i])) for i in picked),
    )
