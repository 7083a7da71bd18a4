"""``paper`` terrain mode: eq 9-16 of the paper, exactly, flaws included.

Each cycle stores the line points under the right and left tracks, P_bR(k) and P_bL(k) (the line
interpolated at y = -W/2 and +W/2, in that cycle's body frame), v(k) and the inclinometer pitch.
Then:

- eq 10-11: the minimum dk with  x_b(k-dk) cos(pitch(k-dk)) - sum_{n=1..dk} v(k-n) T cos(pitch(k-n))
  < D_tr, searched separately for each track;
- step 3: P'_b = linear interpolation of P_b(k-dk+1) and P_b(k-dk) at D_tr;
- eq 9 / 12: roll = roll_3DM(k) + atan((z'_L - z'_R) / W);
- eq 14: P'_bF(k) = (D_tr, 0, (z'_L + z'_R) / 2);
- eq 15: P'_bF(k-dk3) = P_bF(k-dk3) - (sum v T cos(pitch), 0, -sum v T sin(pitch)), with dk3 the
  minimum dk for which |P'_bF(k) P'_bF(k-dk3)| >= L_fr;
- eq 13 / 16: pitch = pitch_3DM(k) - atan(dz / dx) over those two points.

T is the time between the stored cycles (T_s in the paper; equal in virtual time).

Flaws kept on purpose (docs/terrain.md): omega is ignored (stored points slide straight along
X_b, so while turning they land in the wrong place); stored z values are in the body frames of
earlier cycles, each at its own pitch and roll, yet are combined as if in the current one; only
the single pose at D_tr is predicted, nothing nearer, under the vehicle or behind, and nothing is
remembered once it passes D_tr; the inclinometer is used as read (no acceleration compensation).
Where the current line is already nearer than D_tr (dk = 0) there is no newer point to
interpolate with, and the current point is used as it is.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mas.terrain.health import SensorHealth
from vehicle.params import VehicleParams
from vehicle.prediction import SampleFlag, TerrainPrediction, TerrainSample, TerrainStatus

FloatArray = NDArray[np.float64]

# columns of PaperTerrainModel._cols
_T, _RIGHT, _LEFT, _V, _PITCH, _Z_FRONT = 0, slice(1, 4), slice(4, 7), 7, 8, 9
_NCOLS = 10


@dataclass(frozen=True)
class _Entry:
    t: float
    right: tuple[float, float, float]  # P_bR(k): NaN if the line did not reach y = -W/2
    left: tuple[float, float, float]
    v: float
    pitch: float  # theta_3DM-Pitch(k)
    z_front: float  # z'_bF(k) of eq 14 computed at k (NaN if it could not be)


def track_points(points_b: FloatArray, half_width_m: float) -> tuple[FloatArray, FloatArray]:
    """(P_bR, P_bL): the line interpolated at y = -W/2 and y = +W/2 (NaN if it does not span it)."""
    nan3 = np.full(3, np.nan)
    pts = np.asarray(points_b, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3:
        return nan3, nan3.copy()
    pts = pts[np.isfinite(pts).all(axis=1)]
    if pts.shape[0] < 2:
        return nan3, nan3.copy()
    pts = pts[np.argsort(pts[:, 1])]
    y = pts[:, 1]
    out = []
    for target in (-half_width_m, half_width_m):
        if y[0] <= target <= y[-1]:
            out.append(
                np.array([np.interp(target, y, pts[:, 0]), target, np.interp(target, y, pts[:, 2])])
            )
        else:
            out.append(nan3.copy())
    return out[0], out[1]


class PaperTerrainModel:
    """The ``paper`` mode. Pure: all inputs are arguments, including ``now``."""

    mode = "paper"

    def __init__(self, vehicle: VehicleParams, *, max_history: int = 4000) -> None:
        self.p = vehicle
        self._hist: list[_Entry] = []
        self._max_history = max_history
        self.last_contact: tuple[FloatArray, FloatArray] | None = None  # (P'_bR, P'_bL)
        # per cycle: the displacement sums and pitches by dk, shared by both tracks and eq 13
        # (rebuilt when the history changes; the eq 14 z_front written back does not enter them)
        self._by_dk: tuple[FloatArray, FloatArray, FloatArray] | None = None
        # the history's numbers as columns too (row j = self._hist[j]), so a cycle's arrays are
        # slices rather than arrays built from thousands of entries
        self._cols = np.zeros((max_history + 1, _NCOLS))

    def update(  # noqa: PLR0917 (the per-cycle contract: one positional per input)
        self,
        now: float,
        points_b: FloatArray,
        v_mps: float,
        omega_rad_s: float,
        roll_rad: float,
        pitch_rad: float,
        *,
        camera: SensorHealth = SensorHealth.OK,
        inclinometer: SensorHealth = SensorHealth.OK,
        **_ignored: object,
    ) -> TerrainPrediction:
        """One cycle (omega and the full mode's extra arguments are ignored, as in the paper)."""
        del omega_rad_s
        if not all(math.isfinite(x) for x in (now, v_mps)):
            return TerrainPrediction.unknown(TerrainStatus.FAULT)
        if SensorHealth.FAULT in (camera, inclinometer):
            return TerrainPrediction.unknown(TerrainStatus.FAULT)
        if SensorHealth.STALE in (camera, inclinometer):
            return TerrainPrediction.unknown(TerrainStatus.STALE)
        if not (math.isfinite(roll_rad) and math.isfinite(pitch_rad)):
            return TerrainPrediction.unknown(TerrainStatus.FAULT)
        right, left = track_points(points_b, self.p.track_width_m / 2.0)
        self._append(now, right, left, v_mps, pitch_rad)
        pred_r = self._contact(0)
        pred_l = self._contact(1)
        self.last_contact = (pred_r, pred_l)
        d_tr = self.p.d_tr_m
        droll = math.atan((pred_l[2] - pred_r[2]) / self.p.track_width_m)  # eq 9
        z_front = 0.5 * (pred_l[2] + pred_r[2])  # eq 14
        last = self._hist[-1]
        self._hist[-1] = _Entry(last.t, last.right, last.left, last.v, last.pitch, z_front)
        self._cols[len(self._hist) - 1, _Z_FRONT] = z_front
        dpitch = self._pitch(z_front)  # eq 13, 15
        roll = roll_rad + droll  # eq 12
        pitch = pitch_rad + dpitch  # eq 16
        if not (math.isfinite(roll) and math.isfinite(pitch)):
            return TerrainPrediction(TerrainStatus.UNKNOWN)
        sample = TerrainSample(d_tr, roll, pitch, SampleFlag.NONE)
        return TerrainPrediction(TerrainStatus.OK, (sample,), d_tr, d_tr, 0.0)

    # ------------------------------------------------------------------ eq 10-16

    def _append(
        self, now: float, right: FloatArray, left: FloatArray, v: float, pitch: float
    ) -> None:
        entry = _Entry(
            now,
            (float(right[0]), float(right[1]), float(right[2])),
            (float(left[0]), float(left[1]), float(left[2])),
            v,
            pitch,
            math.nan,
        )
        self._by_dk = None
        h, cols = self._hist, self._cols
        if h and h[-1].v == 0.0 and now >= h[-1].t:
            h[-1] = entry  # no displacement since: the newer entry is at the same place
        else:
            h.append(entry)
        row = cols[len(h) - 1]
        row[_T], row[_V], row[_PITCH], row[_Z_FRONT] = now, v, pitch, math.nan
        row[_RIGHT], row[_LEFT] = entry.right, entry.left
        if len(h) > self._max_history:
            drop = len(h) - self._max_history
            del h[:drop]
            cols[: len(h)] = cols[drop : drop + len(h)].copy()

    def _col(self, j: int | slice) -> FloatArray:
        """Column(s) ``j`` of the history as a fresh contiguous array (the layout the arrays
        built from the entries had, so numpy takes the same code paths: bit-identical)."""
        out: FloatArray = self._cols[: len(self._hist), j].copy()
        return out

    def _displacements(self) -> tuple[FloatArray, FloatArray]:
        """For dk = 0..n-1: sum_{n=1..dk} v(k-n) T cos(pitch(k-n)), and the same with sin."""
        cx, sz, _ = self._history_by_dk()
        return cx, sz

    def _history_by_dk(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(cos sums, sin sums, pitch) by dk, computed once per history change."""
        if self._by_dk is None:
            cx, sz = self._sums()
            pitch = self._col(_PITCH)[::-1]
            self._by_dk = (cx, sz, pitch)
        return self._by_dk

    def _sums(self) -> tuple[FloatArray, FloatArray]:
        t, v, p = self._col(_T), self._col(_V), self._col(_PITCH)
        step = np.diff(t) * v[:-1]  # v(j) * (t(j+1) - t(j)): the travel from j to j+1
        cx = np.concatenate(([0.0], np.cumsum((step * np.cos(p[:-1]))[::-1])))
        sz = np.concatenate(([0.0], np.cumsum((step * np.sin(p[:-1]))[::-1])))
        return cx, sz  # index dk

    def _contact(self, side: int) -> FloatArray:
        """P'_b at D_tr for the right (0) or left (1) track: eq 10/11 and step 3."""
        pts = self._col(_LEFT if side else _RIGHT)[::-1]  # index dk
        disp, _, pitch = self._history_by_dk()
        x_lev = pts[:, 0] * np.cos(pitch) - disp
        d_tr = self.p.d_tr_m
        hits = np.flatnonzero(x_lev < d_tr)  # NaN compares False
        if hits.size == 0:
            return np.full(3, np.nan)
        dk = int(hits[0])
        if dk == 0:
            current: FloatArray = pts[0].copy()
            return current
        x1, x0 = x_lev[dk - 1], x_lev[dk]  # x1 >= D_tr > x0, or x1 unknown
        w = (x1 - d_tr) / (x1 - x0)
        out: FloatArray = pts[dk - 1] + w * (pts[dk] - pts[dk - 1])
        return out

    def _pitch(self, z_front_now: float) -> float:
        """Delta theta_pitch of eq 13 with eq 15's displacement."""
        if not math.isfinite(z_front_now):
            return math.nan
        h = self._hist
        zf = self._col(_Z_FRONT)[::-1]
        cx, sz = self._displacements()
        dz = z_front_now - (zf + sz)  # z'_bF(k) - z'_bF(k - dk3)
        length = np.hypot(cx, dz)
        ok = np.flatnonzero((np.arange(len(h)) >= 1) & (length >= self.p.track_length_m))
        if ok.size == 0:
            return math.nan
        dk3 = int(ok[0])
        if not math.isfinite(dz[dk3]) or cx[dk3] <= 0:
            return math.nan
        return -math.atan(dz[dk3] / cx[dk3])
