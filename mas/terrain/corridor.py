"""The vehicle's predicted resting attitude along its path, from the height grid.

Poses lie on the arc of constant curvature through the current pose, at even horizontal spacing;
at each, the heights under both track centre lines (y = +/-W/2) are read from the grid and the
rigid-track resting pose of ``vehicle.pose`` (solved by mas.terrain.resting) gives the attitude.
Heights are read at twice the solver's sample density and max-pooled onto its samples, so a
feature narrower than a sample spacing still lifts the track. A pose with any unknown cell under
a track is unknown (NaN), never flat. Path distances are the 3-D distance travelled, the
horizontal arc length divided by cos(pitch) along the way, so they match odometry.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mas.terrain.grid import FILLED, HeightGrid
from mas.terrain.resting import RestingSolver

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


def arc_poses(
    x0: float, y0: float, yaw0: float, curvature_per_m: float, h_m: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Poses after a signed horizontal arc length h along a path of constant curvature."""
    if abs(curvature_per_m) < 1e-6:
        c, s = np.cos(yaw0), np.sin(yaw0)
        return x0 + c * h_m, y0 + s * h_m, np.full_like(h_m, yaw0)
    k = curvature_per_m
    yaw = yaw0 + k * h_m
    x = x0 + (np.sin(yaw) - np.sin(yaw0)) / k
    y = y0 - (np.cos(yaw) - np.cos(yaw0)) / k
    return x, y, yaw


@dataclass(frozen=True)
class CorridorPoses:
    h_m: FloatArray  # signed horizontal arc length
    x_m: FloatArray
    y_m: FloatArray
    yaw_rad: FloatArray
    roll_rad: FloatArray  # NaN where unknown
    pitch_rad: FloatArray
    filled: BoolArray  # an assumed (FILLED) cell lies under a track

    @property
    def known(self) -> BoolArray:
        return np.isfinite(self.roll_rad) & np.isfinite(self.pitch_rad)


class PoseEvaluator:
    """Resting poses on the grid for one vehicle geometry (pose axis last throughout).

    The solver uses ``n`` samples per track at ``track_step_m``; each is the highest of the
    grid cells read at ``pool`` finer steps around it (spacing below a cell), so narrow rocks
    are never stepped over and the profile errs high, the safe side.
    """

    def __init__(
        self, track_length_m: float, track_step_m: float, half_width_m: float, cell_m: float
    ) -> None:
        n = max(2, int(np.ceil(track_length_m / track_step_m)) + 1)
        self.solver = RestingSolver(np.linspace(-track_length_m / 2, track_length_m / 2, n))
        spacing = track_length_m / (n - 1)
        k = max(1, int(np.ceil(spacing / (0.9 * cell_m))))
        self._k = k
        nf = k * (n - 1) + 1
        fine = np.linspace(-track_length_m / 2, track_length_m / 2, nf)
        # both tracks' body offsets (along, across): rows [0, nf) left (+Y_b), then right;
        # as matrices that turn (cos yaw, sin yaw) rows into world x and y offsets
        along = np.concatenate((fine, fine))
        across = np.concatenate((np.full(nf, half_width_m), np.full(nf, -half_width_m)))
        self._to_x = np.stack((along, -across), axis=1)  # x = along cos - across sin
        self._to_y = np.stack((across, along), axis=1)  # y = along sin + across cos
        self._n = n
        self._nf = nf
        self.half_width_m = half_width_m

    def heights(self, z_fine: FloatArray) -> FloatArray:
        """(2, n, P) solver heights from (2 nf, P) fine samples: each solver sample is the max
        over the fine samples within half a step of it (NaN propagates)."""
        k, n = self._k, self._n
        f = z_fine.reshape(2, self._nf, -1)
        if k == 1:
            return f
        h = k // 2
        pad = np.full((2, h, f.shape[2]), -np.inf)
        fp = np.concatenate((pad, f, pad), axis=1)
        span = k * (n - 1) + 1
        m = fp[:, 0:span:k].copy()
        for o in range(1, 2 * h + 1):
            np.maximum(m, fp[:, o : o + span : k], out=m)
        return m

    def evaluate(
        self,
        grid: HeightGrid,
        *,
        x_m: FloatArray,
        y_m: FloatArray,
        yaw_rad: FloatArray,
        h_m: FloatArray,
    ) -> CorridorPoses:
        cs = np.stack((np.cos(yaw_rad), np.sin(yaw_rad)))  # (2, P)
        px = self._to_x @ cs  # (2 nf, P)
        px += x_m
        py = self._to_y @ cs
        py += y_m
        z, src = grid.sample(px, py)
        roll, pitch, _ = self.solver.solve(self.heights(z), self.half_width_m)
        filled = (src == FILLED).any(axis=0)
        return CorridorPoses(h_m, x_m, y_m, yaw_rad, roll, pitch, filled)


def path_distances(
    h_m: FloatArray, pitch_rad: FloatArray, pitch_now_rad: float, n_ahead: int
) -> FloatArray:
    """Signed path distance to each pose, laid out [current, ahead..., behind...] with |h|
    increasing within each side.

    Each horizontal step is stretched by 1/cos of the pitch over it (the mean of its ends; an
    unknown pitch counts as the current one), so distances match what odometry will count.
    """
    p = np.where(np.isfinite(pitch_rad), pitch_rad, pitch_now_rad)
    p[0] = pitch_now_rad
    prev = np.arange(-1, h_m.size - 1)
    prev[0] = 0
    if 1 + n_ahead < h_m.size:
        prev[1 + n_ahead] = 0  # both sides start from the current pose
    ds = np.abs(h_m - h_m[prev]) / np.cos(0.5 * (p + p[prev]))
    ds[0] = 0.0
    total = np.cumsum(ds)
    total[1 + n_ahead :] -= total[n_ahead]  # restart the sum behind
    out: FloatArray = np.sign(h_m) * total
    return out
