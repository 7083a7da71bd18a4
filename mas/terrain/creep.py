"""The creep: paper assumption 2 applied again at a sensing frontier, bounded by the CG.

A laser fixed to the body cannot see past a crest while the vehicle is still pitched up on the
incline, nor into the shadow beyond an edge: the corridor ends at the last sensed ground, the
supervisor stops before it, and without more the robot waits there for ever. A user expects it
to crest the hill at a crawl and see again.

So when the vehicle has (nearly) stopped at the frontier, the never-sensed ground under the
front of its tracks takes the current contact plane (FILLED), as far as keeps the **centre of
gravity over sensed ground**: the poses become known until the centre reaches the end of the
sensed ground (minus ``creep_cg_margin_m``; the supervisor's ``unknown_margin_m`` comes on top),
and the terrain status is UNKNOWN while this lasts, so the supervisor crawls. Why that much and
no more: with its CG over ground it rests on and the front over ground that can only be lower
(the laser would have hit anything standing above its ray), a rigid vehicle at crawl speed
rests as it does now whatever the unseen ground is, even a cliff. On a rounded crest the body
pitches down as the CG moves over the sensed part of the curve, the line comes back onto the
ground beyond, the sensed ground grows and the creep moves on with it. A sharp crest or an edge
keeps its secret until the CG passes it, which the creep never allows: there the robot stops
with its front over the edge (docs/terrain.md, "Known limits").

The frontier is found on sensed cells only (MEASURED or BRIDGED, never FILLED), so the creep is
anchored to the world: filling does not move it on.

That argument needs the laser's ray to pass OVER the unseen ground. Where the sensed ground
just before the frontier rises above the contact plane (``frontier_rises``: a rock's face, a
step up), the line ends ON a face: the ray stopped there and nothing bounds the ground behind
it, which may rise further (the rock's top). Such a frontier is blocked: the robot stops before
it, the safe answer.

A gap with sensed ground beyond it is no frontier but a hole in the map: ground the camera was
down for (a stall), a shadow behind a bump or an edge, ground the line jumped over. The current
plane says nothing about it. A gap no longer than half the track (less a margin) is spanned: with
the CG anywhere over it, the tracks rest on sensed ground on both sides, so the creep crawls over
it, the gap taking the straight line between the sensed ground on either side (FILLED). A longer
gap (a ditch) is never filled: the robot stops before it as before any unknown ground.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from mas.terrain.corridor import arc_poses
from mas.terrain.grid import BRIDGED, CREPT, MEASURED, HeightGrid

FloatArray = NDArray[np.float64]

_HOLE_M = 0.15  # an unsensed stretch this long ends the sensed ground (shorter ones are
# holes the pose evaluator bridges, mas.terrain.corridor.bridge_track_holes)


_SPAN_MARGIN_M = 0.05  # a gap this much shorter than half the track is spanned


class Gap(NamedTuple):
    """The first unsensed stretch under one track: sample indices along the path."""

    start: int
    resume: int | None  # first sensed sample after it within reach, None: a frontier


class Frontier(NamedTuple):
    """What the planner found ahead: where the sensed ground first ends, and how."""

    end_m: float  # path distance from the centre to the first gap under either track
    kind: str  # "none" (sensed to the reach), "frontier", "span" (short gaps), "blocked"
    gaps: tuple[Gap | None, Gap | None]  # left, right


class CreepPlanner:
    """Where the sensed ground ends ahead of the tracks, and the cells the creep may fill."""

    def __init__(self, track_length_m: float, half_width_m: float, cell_m: float, reach_m: float):
        self.half_len = track_length_m / 2.0
        self.hw = half_width_m
        self.step = 0.7 * cell_m
        self._run = max(1, round(_HOLE_M / self.step))
        self._span = max(0, round((self.half_len - _SPAN_MARGIN_M) / self.step))
        self._beyond = max(1, round(self.half_len / self.step))
        self.h = np.arange(0.0, reach_m + 1e-9, self.step)  # along the path from the centre
        # lateral offsets of the filled strip: the track centre line and a cell either side
        self._lat = np.array([-cell_m, 0.0, cell_m])

    def _tracks(
        self, x: float, y: float, yaw: float, kappa: float
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
        px, py, pyaw = arc_poses(x, y, yaw, kappa, self.h)
        nx, ny = -np.sin(pyaw), np.cos(pyaw)  # left normal
        return px, py, nx, ny, pyaw

    def ground_end(
        self, grid: HeightGrid, x: float, y: float, yaw: float, kappa: float
    ) -> Frontier:
        """Where the sensed ground under either track first ends (an unsensed stretch of
        _HOLE_M), and whether that is a frontier (no sensed ground within half a track beyond),
        a gap the tracks span (sensed ground resumes within half a track less a margin) or a
        longer gap (blocked)."""
        px, py, nx, ny, _ = self._tracks(x, y, yaw, kappa)
        end = float(self.h[-1])
        gaps: list[Gap | None] = []
        for side in (1.0, -1.0):
            _, src = grid.sample(px + side * self.hw * nx, py + side * self.hw * ny)
            gaps.append(self._gap((src == MEASURED) | (src == BRIDGED)))
        starts = [float(self.h[g.start]) for g in gaps if g is not None]
        if not starts:
            return Frontier(end, "none", (gaps[0], gaps[1]))
        end = min(starts)
        kinds = set()
        for g in gaps:
            if g is None:
                continue
            if g.resume is None:
                kinds.add("frontier")
            elif g.resume - g.start <= self._span:
                kinds.add("span")
            else:
                kinds.add("blocked")
        kind = next(k for k in ("blocked", "frontier", "span") if k in kinds)
        return Frontier(end, kind, (gaps[0], gaps[1]))

    def _gap(self, sensed: NDArray[np.bool_]) -> Gap | None:
        hole = ~sensed
        m = self._run
        if hole.size < m:
            return None
        # a run of m holes starts at i when the count of holes in [i, i + m) is m
        c = np.concatenate(([0], np.cumsum(hole)))
        first = np.flatnonzero((c[m:] - c[:-m]) == m)
        if not first.size:
            return None
        i = int(first[0])
        after = np.flatnonzero(sensed[i + m : i + m + self._beyond])
        return Gap(i, i + m + int(after[0]) if after.size else None)

    def frontier_rises(
        self,
        grid: HeightGrid,
        pose: tuple[float, float, float, float],
        r_wb: FloatArray,
        kappa: float,
        f: Frontier,
        *,
        tol_m: float,
    ) -> bool:
        """True when the sensed ground just before a frontier stands more than ``tol_m`` above
        the current contact plane: the line ends on a rising face (a rock, a step up), not
        over a crest. The laser stopped on that face, so nothing bounds the ground behind it:
        it may rise further (the rock's top), and the plane would hide it."""
        x, y, yaw, z = pose
        n = r_wb[:, 2]
        if n[2] < 0.1:
            return True
        px, py, nx, ny, _ = self._tracks(x, y, yaw, kappa)
        for side, g in zip((1.0, -1.0), f.gaps, strict=True):
            if g is None or g.resume is not None or g.start < 1:
                continue
            k = np.arange(max(0, g.start - self._run), g.start)
            sx = px[k] + side * self.hw * nx[k]
            sy = py[k] + side * self.hw * ny[k]
            zs, src = grid.sample(sx, sy)
            sensed = ((src == MEASURED) | (src == BRIDGED)) & np.isfinite(zs)
            if not sensed.any():
                continue
            plane = z - (n[0] * (sx - x) + n[1] * (sy - y)) / n[2]
            if float(np.max((zs - plane)[sensed])) > tol_m:
                return True
        return False

    def span(
        self, grid: HeightGrid, pose: tuple[float, float, float, float], kappa: float, f: Frontier
    ) -> None:
        """Never-sensed cells of each short gap take the straight line between the sensed
        ground on either side of it (assumed: CREPT)."""
        x, y, yaw, _ = pose
        px, py, nx, ny, _ = self._tracks(x, y, yaw, kappa)
        for side, g in zip((1.0, -1.0), f.gaps, strict=True):
            if g is None or g.resume is None or g.resume - g.start > self._span or g.start < 1:
                continue
            ends = np.array([g.start - 1, g.resume])
            off = side * self.hw
            z_end, _ = grid.sample(px[ends] + off * nx[ends], py[ends] + off * ny[ends])
            if not np.all(np.isfinite(z_end)):
                continue
            k = np.arange(g.start, g.resume)
            t = (k - ends[0]) / (ends[1] - ends[0])
            z = z_end[0] + t * (z_end[1] - z_end[0])
            xs = [px[k] + (off + lat) * nx[k] for lat in self._lat]
            ys = [py[k] + (off + lat) * ny[k] for lat in self._lat]
            grid.write_filled(
                grid.index(np.concatenate(xs), np.concatenate(ys)), np.tile(z, 3), CREPT
            )

    def fill(
        self,
        grid: HeightGrid,
        pose: tuple[float, float, float, float],
        r_wb: FloatArray,
        kappa: float,
        upto_m: float,
    ) -> None:
        """Never-sensed cells under both tracks up to path distance ``upto_m`` from the centre
        take the current contact plane (assumed: CREPT)."""
        x, y, yaw, z = pose
        px, py, nx, ny, _ = self._tracks(x, y, yaw, kappa)
        keep = self.h <= upto_m
        px, py, nx, ny = px[keep], py[keep], nx[keep], ny[keep]
        if px.size == 0:
            return
        n = r_wb[:, 2]  # the contact plane's normal in the world
        if n[2] < 0.1:
            return  # not a plane anything rests on
        xs, ys = [], []
        for side in (1.0, -1.0):
            for lat in self._lat:
                off = side * self.hw + lat
                xs.append(px + off * nx)
                ys.append(py + off * ny)
        fx = np.concatenate(xs)
        fy = np.concatenate(ys)
        fz = z - (n[0] * (fx - x) + n[1] * (fy - y)) / n[2]
        grid.write_filled(grid.index(fx, fy), fz, CREPT)


def creep_reach_m(track_length_m: float, max_ahead_m: float) -> float:
    """How far ahead of the centre the planner looks: the corridor and the tracks' front."""
    return max_ahead_m + track_length_m / 2.0 + 0.05
