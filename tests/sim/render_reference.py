"""The numpy formulation of sim.render's line drawing that the compiled kernels
(sim.kernels.line_pieces, draw_pieces) replaced, kept as their reference: ``reference_draw``
is the former ``LaserRenderer._draw`` (call it with the renderer as ``self``).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from sim.render import _MAX_GAP_M, LaserRenderer

FloatArray = NDArray[np.float64]


def reference_draw(
    self: LaserRenderer,
    cols: FloatArray,
    rows: FloatArray,
    gain: FloatArray,
    ok: NDArray[np.bool_],
    points_b: FloatArray,
) -> tuple[NDArray[np.uint8], FloatArray]:
    c = self.conditions
    h, w = c.height_px, c.width_px
    img = self._background().copy()
    truth = np.full(w, np.nan)
    ec, er, ep = _line_samples(cols, rows, gain, ok, points_b)
    keep = (ec >= 0) & (ec < w) & (er > -0.5) & (er < h - 0.5)
    if not keep.any():
        return img, truth
    ec, er, ep = ec[keep], er[keep], ep[keep]
    # one line piece per column, the brightest (two overlap only at occlusion edges)
    best = np.zeros(w)
    np.maximum.at(best, ec, ep)
    top = ep >= best[ec]
    ec, er, ep = ec[top], er[top], ep[top] * c.laser_peak
    if c.speckle > 0:
        ep = ep * np.fmax(1.0 + c.speckle * self._rng.standard_normal(ep.size), 0.0)
    truth[ec] = er
    rr = np.floor(er).astype(np.intp)[:, None] + self._window
    prof = ep[:, None] * np.exp((rr - er[:, None]) ** 2 * (-0.5 / c.line_sigma_px**2))
    inside = (rr >= 0) & (rr < h)
    flat = (rr * w + ec[:, None])[inside]
    view = img.reshape(-1)
    view[flat] = np.fmin(view.take(flat) + prof[inside], 255.0).astype(np.uint8)
    return img, truth


def _line_samples(
    cols: FloatArray,
    rows: FloatArray,
    gain: FloatArray,
    ok: NDArray[np.bool_],
    points_b: FloatArray,
) -> tuple[NDArray[np.intp], FloatArray, FloatArray]:
    """Integer columns with the line's row and brightness there: neighbouring hits that are close
    in space are joined by linear interpolation; a hit joined to neither neighbour is drawn in
    its own column."""
    step = points_b[1:] - points_b[:-1]
    gap = np.sqrt(np.add.reduce(step * step, axis=1))  # linalg.norm's arithmetic, less overhead
    joined = ok[:-1] & ok[1:] & (gap < _MAX_GAP_M)  # NaN gaps compare False
    linked = np.zeros(ok.shape, dtype=bool)
    linked[:-1] |= joined
    linked[1:] |= joined
    lone = np.nonzero(ok & ~linked)[0]
    a = np.concatenate([np.nonzero(joined)[0], lone])
    b = np.concatenate([np.nonzero(joined)[0] + 1, lone])
    if a.size == 0:
        empty = np.zeros(0)
        return np.zeros(0, dtype=np.intp), empty, empty
    c0, c1 = cols[a], cols[b]
    single = a == b
    lo = np.where(single, np.rint(c0), np.ceil(np.fmin(c0, c1)))
    hi = np.where(single, lo + 1, np.ceil(np.fmax(c0, c1)))  # half-open: shared ends drawn once
    width = int((hi - lo).max())
    grid = lo[:, None] + np.arange(max(width, 1))  # (pairs, columns per pair)
    span = np.where(single, 1.0, c1 - c0)[:, None]
    f = np.where(single[:, None], 0.0, (grid - c0[:, None]) / span)
    valid = grid < hi[:, None]
    r0, g0 = rows[a][:, None], gain[a][:, None]
    row = r0 + f * (rows[b][:, None] - r0)
    peak = g0 + f * (gain[b][:, None] - g0)
    return grid[valid].astype(np.intp), row[valid], peak[valid]
