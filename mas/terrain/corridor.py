"""The vehicle's predicted resting attitude along its path, from the height grid.

Poses lie on the arc of constant curvature through the current pose, at even horizontal spacing;
at each, the heights under both track centre lines (y = +/-W/2) are read from the grid and the
rigid-track resting pose of ``vehicle.pose`` (its exact ``RestingSolver``) gives the attitude.
Heights are read at twice the solver's sample density and max-pooled onto its samples, so a
feature narrower than a sample spacing still lifts the track. A pose with unknown ground under a
track is unknown (NaN), never flat; only a short hole inside the track's span, with sensed ground
on both sides, is bridged (see :func:`bridge_track_holes`). Path distances are the 3-D distance travelled, the
horizontal arc length divided by cos(pitch) along the way, so they match odometry.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mas.terrain.grid import ASSUMED_MIN, CREPT, HeightGrid
from vehicle.pose import RestingPose, RestingSolver

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

_FILLED_SHARE = 0.1
# a hole of up to this many track samples (14 cm) inside a track is bridged
MAX_BRIDGED_SAMPLES = 2
# a rocking pose's other end this close to tipping at rest (units of g) is the prediction
ROCK_MARGIN_G = 0.1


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
    filled: BoolArray  # over a tenth of the cells under the tracks are assumed (FILLED, CREPT)
    crept: BoolArray  # over a tenth are the creep's (CREPT): known only thanks to the creep

    @property
    def known(self) -> BoolArray:
        return np.isfinite(self.roll_rad) & np.isfinite(self.pitch_rad)


class PoseEvaluator:
    """Resting poses on the grid for one vehicle geometry (pose axis last throughout).

    The solver uses ``n`` samples per track at ``track_step_m``; each is the highest sensed
    grid cell among reads at finer steps (below a cell) within half a step around it, so narrow
    rocks are never stepped over and the profile errs high, the safe side. A window with no
    sensed cell at all is unknown; an isolated hole in an otherwise sensed window is not (the
    map is written point by point, and a diagonal strip can miss a cell corner).
    """

    def __init__(
        self,
        track_length_m: float,
        track_step_m: float,
        half_width_m: float,
        cell_m: float,
        *,
        cg_height_m: float | None = None,
    ) -> None:
        n = max(2, int(np.ceil(track_length_m / track_step_m)) + 1)
        centres = np.linspace(-track_length_m / 2, track_length_m / 2, n)
        self.solver = RestingSolver(centres, half_width_m)
        spacing = track_length_m / (n - 1)
        k = max(1, int(np.ceil(spacing / (0.9 * cell_m))))
        # each window: k + 1 reads from -half to +half a step (the end windows reach half a
        # step beyond the track ends too: a cell there is still evidence about the ground the
        # end rests on, and a hole under the very end would otherwise leave the pose unknown)
        offs = np.linspace(-spacing / 2, spacing / 2, k + 1)
        along = centres[:, None] + offs[None, :]
        self._w = k + 1
        self._n = n
        # rows ordered (window offset, track, sample), left track (+Y_b) first: the window
        # max then reduces the leading axis, an order of magnitude faster in numpy than a
        # short inner one; these turn (cos yaw, sin yaw) into x, y
        a = np.concatenate((along.T, along.T), axis=1).ravel()
        c = np.concatenate(
            (np.full((k + 1, n), half_width_m), np.full((k + 1, n), -half_width_m)), axis=1
        ).ravel()
        self._to_x = np.stack((a, -c), axis=1)  # x = along cos - across sin
        self._to_y = np.stack((c, a), axis=1)  # y = along sin + across cos
        self.half_width_m = half_width_m
        # static levers for judging the two ends of a rocking (balanced) pose; None: the tie rule
        self._levers = (
            (track_length_m / (2.0 * cg_height_m), half_width_m / cg_height_m)
            if cg_height_m
            else None
        )

    def evaluate(
        self,
        grid: HeightGrid,
        *,
        x_m: FloatArray,
        y_m: FloatArray,
        yaw_rad: FloatArray,
        h_m: FloatArray,
    ) -> CorridorPoses:
        cs = np.empty((2, yaw_rad.size))
        np.cos(yaw_rad, out=cs[0])
        np.sin(yaw_rad, out=cs[1])
        px = self._to_x @ cs
        px += x_m
        py = self._to_y @ cs
        py += y_m
        z, src = grid.at(grid.index(px, py))
        assumed = src >= ASSUMED_MIN
        shape = (self._w, 2 * self._n, -1)
        # (2 tracks, n, window, P) -> highest read per window (NaN only if none). Sensed cells
        # first: an assumed cell counts only where its window has nothing sensed, so the
        # plane filled into a hole (often a shadow behind a crest, lower than the plane) never
        # props up a later pose.
        sensed = _window_max(np.where(assumed, np.nan, z), shape)
        heights = np.where(np.isnan(sensed), _window_max(z, shape), sensed).reshape(2, self._n, -1)
        heights = bridge_track_holes(heights)
        roll, pitch = self._rest(heights)
        # FILLED when assumed cells carry a real share of the pose (a few isolated filled
        # holes in sensed ground do not)
        share = _FILLED_SHARE * src.shape[0]
        if assumed.any():
            filled = assumed.sum(axis=0) > share
            crept = (src == CREPT).sum(axis=0) > share
        else:
            filled = crept = np.zeros(x_m.shape, bool)
        return CorridorPoses(h_m, x_m, y_m, yaw_rad, roll, pitch, filled, crept)

    def _rest(self, heights: FloatArray) -> tuple[FloatArray, FloatArray]:
        """(roll, pitch) per pose. On twisted ground a pose balances on two diagonal contacts
        and may rock between the ends of an interval of rests (vehicle.pose). The prediction is
        the tie rule's end (the simulator's), unless the other end comes within ROCK_MARGIN_G
        of tipping at rest (eq 25/27) with less margin: then the supervisor must see the roll
        the vehicle may fall into (a twisted approach to a steep side slope flips the rest by
        14 degrees within 4 cm)."""
        if self._levers is None or heights.shape[2] > self.solver._chunk:
            rest = self.solver.solve_tracks(heights)
            return rest.roll_rad, rest.pitch_rad
        hi, lo = self.solver.solve_tracks_rocking(heights)
        if lo is None:
            return hi.roll_rad, hi.pitch_rad
        m_lo = _static_margin(lo, self._levers)
        worse = (m_lo < ROCK_MARGIN_G) & (m_lo < _static_margin(hi, self._levers))
        return (
            np.where(worse, lo.roll_rad, hi.roll_rad),
            np.where(worse, lo.pitch_rad, hi.pitch_rad),
        )


def bridge_track_holes(heights: FloatArray, max_gap: int = MAX_BRIDGED_SAMPLES) -> FloatArray:
    """Heights (track, sample, pose) with interior holes of up to ``max_gap`` samples joined
    linearly between the sensed samples on either side; longer holes, and holes at a track's
    ends, stay NaN (unknown).

    Such holes are strips the laser line jumped over between two frames (it runs ahead over a
    convex slope, or a column drops out for a frame): the ground there lies below the rays that
    passed over it, and a rigid track 5 samples longer than the hole spans it on the ground
    either side. A frontier (no sensed ground beyond) is never bridged."""
    nan = np.isnan(heights)
    if not nan.any():
        return heights
    n = heights.shape[1]
    idx = np.arange(n).reshape(1, n, 1)
    prev = np.maximum.accumulate(np.where(nan, -1, idx), axis=1)
    nxt = np.minimum.accumulate(np.where(nan, n, idx)[:, ::-1], axis=1)[:, ::-1]
    ok = nan & (prev >= 0) & (nxt < n) & (nxt - prev - 1 <= max_gap)
    if not ok.any():
        return heights
    lo = np.take_along_axis(heights, np.clip(prev, 0, n - 1), axis=1)
    hi = np.take_along_axis(heights, np.clip(nxt, 0, n - 1), axis=1)
    t = (idx - prev) / np.maximum(nxt - prev, 1)
    out: FloatArray = np.where(ok, lo + t * (hi - lo), heights)
    return out


def _static_margin(rest: RestingPose, levers: tuple[float, float]) -> FloatArray:
    """Static stability margin (units of g, at a = 0 and v*omega = 0) of each pose."""
    lp, lr = levers
    kx = np.sin(rest.pitch_rad)
    cp = np.cos(rest.pitch_rad)
    ky = np.sin(rest.roll_rad) * cp
    kz = np.cos(rest.roll_rad) * cp
    out: FloatArray = np.minimum(lp * kz - np.abs(kx), lr * kz - np.abs(ky))
    return out


def _window_max(z: FloatArray, shape: tuple[int, ...]) -> FloatArray:
    """Highest non-NaN value per window (NaN where a window has none)."""
    out: FloatArray = np.fmax.reduce(z.reshape(shape), axis=0)
    return out


_PREV: dict[tuple[int, int], NDArray[np.intp]] = {}


def _prev_index(size: int, n_ahead: int) -> NDArray[np.intp]:
    """Index of each pose's predecessor toward the vehicle (0 for the first of each side)."""
    prev = _PREV.get((size, n_ahead))
    if prev is None:
        prev = np.arange(-1, size - 1)
        prev[0] = 0
        if 1 + n_ahead < size:
            prev[1 + n_ahead] = 0
        prev = _PREV.setdefault((size, n_ahead), prev)
    return prev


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
    prev = _prev_index(h_m.size, n_ahead)  # both sides start from the current pose
    mean = p + p[prev]
    mean *= 0.5
    ds = np.abs(h_m - h_m[prev])
    ds /= np.cos(mean)
    ds[0] = 0.0
    total = np.cumsum(ds)
    total[1 + n_ahead :] -= total[n_ahead]  # restart the sum behind
    out: FloatArray = np.sign(h_m) * total
    return out
