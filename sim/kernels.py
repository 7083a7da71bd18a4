"""Compiled kernels of the simulator (common.jit): bilinear heights, the track samples' heights
and the laser ray march with its visibility test.

Each is the numpy formulation it replaced, point by point with the same operations in the same
order (tests/sim/test_kernels.py keeps those as references): ``Heightmap`` bilinear sampling
(``sim.heightmap``), the track-sample geometry of ``VehicleSim._rest`` and the two-level march
of ``sim.laser_raycast``. On the simulator's arrays (72-108 track samples, 161 rays) numpy's
per-call cost was most of the time.

Heightmap parameters travel as ``table`` (cells, 4): each cell's bilinear coefficients (corner
height, x slope, y slope, twist) and ``hp`` = (nx - 1, ny - 1, 1/resolution, origin x and y
times 1/resolution, nx); the block-max map's as ``mflat`` and ``mp`` = (columns - 1,
rows - 1, scale, x offset, y offset, segment length, lowest height, columns).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from common.jit import kernel

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


@kernel
def height_at(table: FloatArray, hp: FloatArray, x: float, y: float) -> float:
    """Bilinear height at world (x, y), NaN outside the map (edges included)."""
    fx = x * hp[2] - hp[3]
    fy = y * hp[2] - hp[4]
    # inside exactly where sample's clamp fmax(fmin(f, n - 1), 0) leaves f alone (NaN never)
    if not (0.0 <= fx <= hp[0] and 0.0 <= fy <= hp[1]):
        return np.nan
    ix = int(fx)
    iy = int(fy)
    tx = fx - ix
    ty = fy - iy
    i = iy * int(hp[5]) + ix
    z = table[i, 3] * ty
    z += table[i, 1]
    z *= tx
    z += table[i, 0]
    return float(z + table[i, 2] * ty)


@kernel
def heights(table: FloatArray, hp: FloatArray, x: FloatArray, y: FloatArray) -> FloatArray:
    """``height_at`` of every point of the flat arrays x, y (one length)."""
    out = np.empty(x.shape[0])
    for i in range(x.shape[0]):
        out[i] = height_at(table, hp, x[i], y[i])
    return out


@kernel
def track_heights(
    poses: FloatArray,
    cs: FloatArray,
    off: FloatArray,
    lat: FloatArray,
    table: FloatArray,
    hp: FloatArray,
) -> FloatArray:
    """Terrain heights (P, 2, N) under both tracks at planar poses (3, P) (rows x, y, yaw) with
    ``cs`` (2, P) their cos and sin of yaw: sample i of track t at x0 + off_i cos - lat_t sin,
    y0 + off_i sin + lat_t cos (lat = (+W/2, -W/2): left, right)."""
    p = poses.shape[1]
    n = off.shape[0]
    out = np.empty((p, 2, n))
    for q in range(p):
        c = cs[0, q]
        s = cs[1, q]
        for t in range(2):
            for i in range(n):
                px = poses[0, q] + off[i] * c + (-lat[t]) * s
                py = poses[1, q] + off[i] * s + lat[t] * c
                out[q, t, i] = height_at(table, hp, px, py)
    return out


@kernel
def _block_max(mflat: FloatArray, mp: FloatArray, x: float, y: float) -> float:
    """The block-max map's bound for a segment centred at (x, y) (laser_raycast._MaxMap)."""
    bx = int(max(min(x * mp[2] + mp[3], mp[0]), 0.0))
    by = int(max(min(y * mp[2] + mp[4], mp[1]), 0.0))
    return float(mflat[by * int(mp[7]) + bx])


@kernel
def _candidates(
    mflat: FloatArray,
    mp: FloatArray,
    o: FloatArray,
    d: FloatArray,
    length: float,
    segments: int,
    cand: BoolArray,
) -> None:
    """cand[j] for the coarse segments j < ``segments`` of the ray o + t d: could segment j
    (t in [j seg, (j + 1) seg], t < length) touch the terrain?"""
    seg = mp[5]
    low = min(d[2], 0.0) * seg
    for j in range(segments):
        t0 = j * seg
        mid = t0 + 0.5 * seg
        bound = _block_max(mflat, mp, o[0] + d[0] * mid, o[1] + d[1] * mid)
        cand[j] = (o[2] + d[2] * t0 + low <= bound) and t0 < length


@kernel
def _segments(longest: float, seg: float) -> int:
    return max(1, math.ceil(longest / seg))


@kernel
def march_rays(
    table: FloatArray,
    hp: FloatArray,
    mflat: FloatArray,
    mp: FloatArray,
    o: FloatArray,
    dirs: FloatArray,
    limits: FloatArray,
    spacing: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    """laser_raycast.march: (t, approach) of each ray of ``dirs`` (R, 3) from ``o``;
    ``limits`` = (max range, fine step dt of the window), ``spacing`` the window's k + 1
    offsets from its start (4 segments long)."""
    rays = dirs.shape[0]
    seg = mp[5]
    max_range = limits[0]
    dt = limits[1]
    t_hit = np.full(rays, np.nan)
    approach = np.full(rays, np.nan)
    length = np.empty(rays)
    for r in range(rays):
        dz = dirs[r, 2]
        floor_t = (o[2] - mp[6]) / -dz + seg if dz < 0 else np.inf
        length[r] = min(floor_t, max_range)
    segments = _segments(length.max() if rays else 0.0, seg)
    cand = np.empty(segments, dtype=np.bool_)
    k1 = spacing.shape[0]
    for r in range(rays):
        d = dirs[r]
        _candidates(mflat, mp, o, d, length[r], segments, cand)
        s = 0
        while True:
            while s < segments and not cand[s]:
                s += 1
            if s == segments:
                break
            for j in range(s, min(s + 4, segments)):  # the window's 4 segments are done
                cand[j] = False
            t_begin = s * seg
            prev = np.nan
            for i in range(k1):
                ts = t_begin + spacing[i]
                clear = (o[2] + ts * d[2]) - height_at(
                    table, hp, o[0] + ts * d[0], o[1] + ts * d[1]
                )
                if clear <= 0:
                    if i > 0 and prev > 0:  # refined between the last two fine samples
                        drop = prev - clear
                        t_hit[r] = ts - dt * -clear / drop
                        approach[r] = drop / dt
                    else:  # the window starts under the surface: no refinement
                        t_hit[r] = ts
                    s = segments  # resolved
                    break
                prev = clear
        if t_hit[r] > max_range:
            t_hit[r] = np.nan
            approach[r] = np.nan
    return t_hit, approach


@kernel
def visible(
    table: FloatArray,
    hp: FloatArray,
    mflat: FloatArray,
    mp: FloatArray,
    eye: FloatArray,
    points: FloatArray,
    tolerance_m: float,
    spacing: FloatArray,
) -> BoolArray:
    """laser_raycast.visible_from: does the segment eye -> point stay above the terrain (the
    last ``tolerance_m`` excepted)? ``spacing``: the k + 1 fine offsets over one segment."""
    n = points.shape[0]
    seg = mp[5]
    out = np.zeros(n, dtype=np.bool_)
    dirs = np.empty((n, 3))
    reach = np.empty(n)
    longest = -np.inf
    for r in range(n):
        v0 = points[r, 0] - eye[0]
        v1 = points[r, 1] - eye[1]
        v2 = points[r, 2] - eye[2]
        length = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
        reach[r] = np.nan
        if not math.isfinite(length):
            continue
        inv = max(length, 1e-12)
        dirs[r, 0] = v0 / inv
        dirs[r, 1] = v1 / inv
        dirs[r, 2] = v2 / inv
        reach[r] = max(length - tolerance_m, 0.0)
        longest = max(longest, reach[r])
    if longest == -np.inf:
        return out
    segments = _segments(longest, seg)
    cand = np.empty(segments, dtype=np.bool_)
    k1 = spacing.shape[0]
    for r in range(n):
        if reach[r] != reach[r]:
            continue
        d = dirs[r]
        _candidates(mflat, mp, eye, d, reach[r], segments, cand)
        seen = True
        for j in range(segments):
            if not cand[j]:
                continue
            t_begin = j * seg
            for i in range(k1):
                ts = t_begin + spacing[i]
                clear = (eye[2] + ts * d[2]) - height_at(
                    table, hp, eye[0] + ts * d[0], eye[1] + ts * d[1]
                )
                if clear <= -1e-3 and ts < reach[r]:
                    seen = False
                    break
            if not seen:
                break
        out[r] = seen
    return out


def warm_up() -> None:
    """Every kernel once on the argument types the simulator passes (common.jit.warm_up)."""
    table = np.zeros((4, 4))
    hp = np.array([1.0, 1.0, 1.0, 0.0, 0.0, 2.0])
    x = np.array([0.5])
    heights(table, hp, x, x)
    track_heights(np.zeros((3, 1)), np.array([[1.0], [0.0]]), x, np.array([0.1, -0.1]), table, hp)
    mflat = np.zeros(9)
    mp = np.array([2.0, 2.0, 1.0, 1.0, 1.0, 0.5, 0.0, 3.0])
    o = np.array([0.0, 0.0, 1.0])
    dirs = np.array([[0.6, 0.0, -0.8]])
    spacing = np.linspace(0.0, 2.0, 5)
    march_rays(table, hp, mflat, mp, o, dirs, np.array([4.0, 0.5]), spacing)
    visible(table, hp, mflat, mp, o, np.array([[0.5, 0.0, 0.0]]), 0.04, spacing)
    cols = np.array([1.2, 2.6, 0.4])
    ok = np.array([True, True, True])
    pts = np.zeros((3, 3))
    ec, er, ep = line_pieces(cols, cols, cols, ok, pts, np.array([4.0, 4.0, 0.03]))
    base = np.zeros((4, 4), dtype=np.uint8)
    base.setflags(write=False)  # the renderer's noise pool is read-only
    img = base.copy()
    draw_pieces(img, base, np.zeros(4), ec, er, ep, np.arange(-1, 2), -0.5)


@kernel
def line_pieces(
    cols: FloatArray,
    rows: FloatArray,
    gain: FloatArray,
    ok: BoolArray,
    points_b: FloatArray,
    size: FloatArray,
) -> tuple[NDArray[np.intp], FloatArray, FloatArray]:
    """sim.render's line samples: integer columns with the line's row and brightness there,
    then only those inside the image (``size`` = (width, height, max gap)) and the brightest
    in each column (ties kept). Neighbouring drawable hits closer than the gap are joined
    (columns between them interpolated), a hit joined to neither is drawn in its own column;
    joined pairs first, then lone hits, each in ray order."""
    n = ok.shape[0]
    w = int(size[0])
    h = size[1]
    joined = np.zeros(n, dtype=np.bool_)
    linked = np.zeros(n, dtype=np.bool_)
    for i in range(n - 1):
        s0 = points_b[i + 1, 0] - points_b[i, 0]
        s1 = points_b[i + 1, 1] - points_b[i, 1]
        s2 = points_b[i + 1, 2] - points_b[i, 2]
        if ok[i] and ok[i + 1] and math.sqrt(s0 * s0 + s1 * s1 + s2 * s2) < size[2]:
            joined[i] = True
            linked[i] = True
            linked[i + 1] = True
    pairs = 0
    for i in range(n):
        pairs += int(joined[i]) + int(ok[i] and not linked[i])
    pa = np.empty(pairs, dtype=np.intp)
    pb = np.empty(pairs, dtype=np.intp)
    k = 0
    for i in range(n - 1):
        if joined[i]:
            pa[k] = i
            pb[k] = i + 1
            k += 1
    for i in range(n):
        if ok[i] and not linked[i]:
            pa[k] = i
            pb[k] = i
            k += 1
    # columns lo <= col < hi of each pair (half-open: shared ends drawn once)
    lo = np.empty(pairs)
    hi = np.empty(pairs)
    count = 0
    for k in range(pairs):
        c0 = cols[pa[k]]
        c1 = cols[pb[k]]
        if pa[k] == pb[k]:
            lo[k] = np.rint(c0)
            hi[k] = lo[k] + 1
        else:
            lo[k] = np.ceil(min(c0, c1))
            hi[k] = np.ceil(max(c0, c1))
        m = 0
        while lo[k] + m < hi[k]:
            m += 1
        count += m
    ec = np.empty(count, dtype=np.intp)
    er = np.empty(count)
    ep = np.empty(count)
    j = 0
    for k in range(pairs):
        a = pa[k]
        b = pb[k]
        span = cols[b] - cols[a]
        m = 0
        while lo[k] + m < hi[k]:
            col = lo[k] + m
            f = 0.0 if a == b else (col - cols[a]) / span
            ec[j] = int(col)
            er[j] = rows[a] + f * (rows[b] - rows[a])
            ep[j] = gain[a] + f * (gain[b] - gain[a])
            j += 1
            m += 1
    # inside the image, then the brightest piece of each column
    best = np.zeros(w)
    keep = np.zeros(count, dtype=np.bool_)
    for j in range(count):
        keep[j] = ec[j] >= 0 and ec[j] < w and er[j] > -0.5 and er[j] < h - 0.5
        if keep[j]:
            best[ec[j]] = max(best[ec[j]], ep[j])
    top = 0
    for j in range(count):
        if keep[j] and ep[j] >= best[ec[j]]:
            ec[top] = ec[j]
            er[top] = er[j]
            ep[top] = ep[j]
            top += 1
    return ec[:top].copy(), er[:top].copy(), ep[:top].copy()


@kernel
def draw_pieces(
    img: NDArray[np.uint8],
    base: NDArray[np.uint8],
    truth: FloatArray,
    ec: NDArray[np.intp],
    er: FloatArray,
    ep: FloatArray,
    window: NDArray[np.intp],
    coef: float,
) -> None:
    """Add each piece's Gaussian profile across the line (rows floor(er) + window, peak ep,
    exp(coef (row - er)^2)) to ``base`` into ``img``, saturating at 255; where pieces overlap
    the last one drawn wins. truth[ec] = er."""
    h = img.shape[0]
    for p in range(ec.shape[0]):
        col = ec[p]
        r = er[p]
        truth[col] = r
        r0 = int(np.floor(r))
        for i in range(window.shape[0]):
            row = r0 + window[i]
            if row < 0 or row >= h:
                continue
            d = row - r
            v = base[row, col] + ep[p] * math.exp(d * d * coef)
            img[row, col] = np.uint8(min(v, 255.0))
