"""Synthetic laser-line frames with known truth, for tests, benchmarks and self-checks.

Not the simulator's renderer (sim/render*.py draws whole scenes); this paints a line profile at
given per-column rows, with the image conditions the extractor must survive: dim and bright
illumination, saturation, sun glare, occlusion and sensor noise. :func:`floor_line_rows` gives
the rows where the laser sheet of a :class:`SensorHead` meets a flat floor, so frames can also
be rendered through the real camera model.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from mas.perception.geometry import CameraIntrinsics, SensorHead

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class LineStyle:
    ambient: float = 30.0  # grey level of the background
    peak: float = 170.0  # line amplitude above the background (may exceed full scale)
    sigma_px: float = 1.2  # Gaussian profile across the line
    noise_std: float = 3.0  # sensor noise, grey levels
    texture_std: float = 0.0  # smooth background texture (ground, shadows), grey levels
    full_scale: float = 255.0


def render_line(
    rows: FloatArray,
    height: int,
    style: LineStyle,
    rng: np.random.Generator,
    *,
    extra: FloatArray | None = None,
) -> NDArray[np.uint8]:
    """A grey frame with a Gaussian line at ``rows`` (NaN = no line in that column).

    ``extra`` (float, same shape) is added before noise and clipping: glare, sky, reflections.
    """
    width = rows.shape[0]
    r = np.arange(height, dtype=np.float64)[:, None]
    centre = np.where(np.isnan(rows), -1e6, rows)[None, :]
    img = style.ambient + style.peak * np.exp(-0.5 * ((r - centre) / style.sigma_px) ** 2)
    if style.texture_std > 0:
        img = img + _texture(height, width, style.texture_std, rng)
    if extra is not None:
        img = img + extra
    if style.noise_std > 0:
        img = img + rng.normal(0.0, style.noise_std, img.shape)
    return np.clip(np.rint(img), 0, style.full_scale).astype(np.uint8)


def glare_blob(
    height: int, width: int, centre: tuple[float, float], radius_px: float, level: float
) -> FloatArray:
    """A broad bright patch (sun glint, reflection): a 2-D Gaussian of ``level`` at (col, row)."""
    r = np.arange(height, dtype=np.float64)[:, None]
    c = np.arange(width, dtype=np.float64)[None, :]
    d2 = (r - centre[1]) ** 2 + (c - centre[0]) ** 2
    out: FloatArray = level * np.exp(-0.5 * d2 / radius_px**2)
    return out


def sky_band(height: int, width: int, rows_px: int, level: float) -> FloatArray:
    """A bright band at the top of the frame fading downwards (sky above the horizon)."""
    r = np.arange(height, dtype=np.float64)[:, None]
    band = level / (1.0 + np.exp((r - rows_px) / 3.0))
    return np.broadcast_to(band, (height, width)).copy()


def _texture(height: int, width: int, std: float, rng: np.random.Generator) -> FloatArray:
    coarse = rng.normal(0.0, 1.0, (height // 16 + 2, width // 16 + 2))
    rows = np.linspace(0, coarse.shape[0] - 1, height)
    cols = np.linspace(0, coarse.shape[1] - 1, width)
    r0 = np.minimum(rows.astype(int), coarse.shape[0] - 2)
    c0 = np.minimum(cols.astype(int), coarse.shape[1] - 2)
    fr, fc = (rows - r0)[:, None], (cols - c0)[None, :]
    tex = (
        coarse[r0][:, c0] * (1 - fr) * (1 - fc)
        + coarse[r0 + 1][:, c0] * fr * (1 - fc)
        + coarse[r0][:, c0 + 1] * (1 - fr) * fc
        + coarse[r0 + 1][:, c0 + 1] * fr * fc
    )
    out: FloatArray = std * tex / max(float(tex.std()), 1e-9)
    return out


def terrain_rows(width: int, height: int, rng: np.random.Generator) -> FloatArray:
    """A plausible line: a gentle curve with a step (a kerb or block) and sub-pixel phases."""
    c = np.arange(width, dtype=np.float64)
    rows = height * 0.6 + height * 0.06 * np.sin(c / (width / 8.0)) + rng.uniform(0, 1, width)
    step = (c > width * 0.55) & (c < width * 0.7)
    rows[step] -= height * 0.08
    return rows


def floor_line_rows(head: SensorHead, floor_z_m: float = 0.0, samples: int = 4001) -> FloatArray:
    """Per column, the row where the laser sheet meets the plane z_b = floor_z_m (NaN if unseen)."""
    n_b, d_b = head.laser_plane_b()
    # the line: n_b . p = d_b and p_z = floor_z; direction = n_b x z
    direction = np.cross(n_b, np.array([0.0, 0.0, 1.0]))
    direction /= np.linalg.norm(direction)
    # a point on it: solve n_x x + n_y y = d_b - n_z z with the smallest-norm (x, y)
    a = n_b[:2]
    p0 = np.zeros(3)
    p0[:2] = a * (d_b - n_b[2] * floor_z_m) / float(a @ a)
    p0[2] = floor_z_m
    s = np.linspace(-6.0, 6.0, samples)
    pts = p0 + s[:, None] * direction
    cols, rows, _inside = head.project(pts)
    front = head.to_camera(pts)[:, 0] > 1e-3
    width, height = head.intrinsics.width_px, head.intrinsics.height_px
    out = np.full(width, np.nan)
    if np.count_nonzero(front) < 2:
        return out
    c, r = cols[front], rows[front]
    order = np.argsort(c)
    c, r = c[order], r[order]
    want = np.arange(width, dtype=np.float64)
    ok = (want >= c[0]) & (want <= c[-1])
    out[ok] = np.interp(want[ok], c, r)
    out[(out < -0.5) | (out > height - 0.5)] = np.nan
    return out


def board_line_rows(head: SensorHead, distance_m: float) -> FloatArray:
    """Per column, the row of the laser line on a board perpendicular to the optical axis at
    x_c = distance_m (NaN where the line is not in the image)."""
    n = np.asarray(head.laser.normal, dtype=np.float64)
    y = np.linspace(-2.0, 2.0, 4001) * distance_m
    z = (head.laser.offset_m - n[0] * distance_m - n[1] * y) / n[2]
    p_c = np.stack([np.full_like(y, distance_m), y, z], axis=1)
    p_b = p_c @ head.extrinsics.r().T + head.extrinsics.t()
    cols, rows, inside = head.project(p_b)
    order = np.argsort(cols[inside])
    c = np.arange(head.intrinsics.width_px, dtype=np.float64)
    out: FloatArray = np.interp(
        c, cols[inside][order], rows[inside][order], left=np.nan, right=np.nan
    )
    return out


@dataclass(frozen=True)
class RenderedFrame:
    """A frame, its true rows, and which columns should (True) or must not (False) have a row."""

    name: str
    image: NDArray[np.uint8]
    truth: FloatArray  # the line's true row per column (NaN where there is none)
    expect_line: NDArray[np.bool_]  # columns where a detection is expected


def condition_frames(
    width: int = 320, height: int = 240, seed: int = 0
) -> dict[str, RenderedFrame]:
    """The standard conditions used by tests and the benchmark, each with known truth."""
    rng = np.random.default_rng(seed)
    out: dict[str, RenderedFrame] = {}
    base = LineStyle()
    scale = height / 240.0

    def add(
        name: str,
        style: LineStyle,
        *,
        extra: FloatArray | None = None,
        hidden: NDArray[np.bool_] | None = None,
    ) -> None:
        truth = terrain_rows(width, height, rng)
        drawn = truth.copy()
        expect = np.ones(width, bool)
        if hidden is not None:
            drawn[hidden] = np.nan
            expect &= ~hidden
        img = render_line(drawn, height, style, rng, extra=extra)
        out[name] = RenderedFrame(name, img, np.where(expect, truth, np.nan), expect)

    add("clean", base)
    add("dim", replace(base, peak=40.0))
    add("bright", replace(base, ambient=150.0, peak=95.0, noise_std=4.0, texture_std=8.0))
    add("saturated", replace(base, peak=700.0, sigma_px=1.5))
    add("noise", replace(base, noise_std=10.0, texture_std=10.0))
    # glare: a saturating blob hides the line in the middle third; elsewhere the line is clear
    glare = glare_blob(height, width, (width * 0.5, height * 0.55), 14.0 * scale, 600.0)
    glare_cols = glare.max(axis=0) > 60.0
    add("glare", base, extra=glare, hidden=glare_cols)
    # occlusion: an obstacle blocks the sheet over a span of columns (no line there at all)
    occluded = np.zeros(width, bool)
    occluded[int(width * 0.2) : int(width * 0.35)] = True
    add("occlusion", replace(base, texture_std=6.0), hidden=occluded)
    # no line at all: textured ground, and a sky band at the top
    truth = np.full(width, np.nan)
    sky = sky_band(height, width, int(20 * scale), 160.0)
    img = render_line(truth, height, replace(base, texture_std=8.0), rng, extra=sky)
    out["no_line"] = RenderedFrame("no_line", img, truth, np.zeros(width, bool))
    return out


@dataclass(frozen=True)
class Checkerboard:
    """A printed board: ``squares`` (cols, rows) of ``square_m``; OpenCV sees the inner corners."""

    squares: tuple[int, int] = (10, 7)
    square_m: float = 0.025
    border_m: float = 0.02  # white margin around the squares (OpenCV needs a quiet zone)

    @property
    def inner_corners(self) -> tuple[int, int]:
        return (self.squares[0] - 1, self.squares[1] - 1)


class CheckerboardRenderer:
    """Renders a :class:`Checkerboard` through a camera model, with distortion.

    Board point (x, y, 0) is at ``r_cv @ p + t_cv_m`` in OpenCV's camera frame (x right, y
    down, z forward). Rays through sub-pixel samples are undistorted with the model (once per
    renderer), intersected with the board plane and shaded, so corners land where
    cv2.projectPoints puts them.
    """

    def __init__(self, intrinsics: CameraIntrinsics, supersample: int = 3) -> None:
        k = intrinsics
        self.intrinsics, self.s = k, supersample
        offs = (np.arange(supersample) + 0.5) / supersample - 0.5
        cols = (np.arange(k.width_px)[:, None] + offs[None, :]).ravel()
        rows = (np.arange(k.height_px)[:, None] + offs[None, :]).ravel()
        cc, rr = np.meshgrid(cols, rows)
        x, y = k.undistort((cc - k.cx_px) / k.fx_px, (rr - k.cy_px) / k.fy_px, iterations=30)
        self.rays = np.stack([x, y, np.ones_like(x)], axis=-1)

    def render(
        self,
        board: Checkerboard,
        r_cv: FloatArray,
        t_cv_m: FloatArray,
        rng: np.random.Generator,
        noise_std: float = 2.0,
    ) -> NDArray[np.uint8]:
        n = r_cv[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            depth = float(n @ t_cv_m) / (self.rays @ n)
        local = (self.rays * depth[..., None] - t_cv_m) @ r_cv  # board coordinates
        u, v = local[..., 0], local[..., 1]
        sq, b = board.square_m, board.border_m
        nx, ny = board.squares
        on_squares = (u >= 0) & (u < nx * sq) & (v >= 0) & (v < ny * sq)
        on_board = (u >= -b) & (u < nx * sq + b) & (v >= -b) & (v < ny * sq + b) & (depth > 0)
        dark = on_squares & ((np.floor(u / sq) + np.floor(v / sq)) % 2 == 0)
        shade = np.where(on_board, np.where(dark, 25.0, 225.0), 110.0)
        k, s = self.intrinsics, self.s
        img: FloatArray = shade.reshape(k.height_px, s, k.width_px, s).mean(axis=(1, 3))
        if noise_std > 0:
            img = img + rng.normal(0.0, noise_std, img.shape)
        out: NDArray[np.uint8] = np.clip(np.rint(img), 0, 255).astype(np.uint8)
        return out


def board_object_points(board: Checkerboard) -> FloatArray:
    """Inner-corner positions on the board (x along the columns), OpenCV's corner order."""
    cx, cy = board.inner_corners
    grid = np.stack(np.meshgrid(np.arange(1, cx + 1), np.arange(1, cy + 1)), -1).reshape(-1, 2)
    out = np.zeros((grid.shape[0], 3))
    out[:, :2] = grid * board.square_m
    return out


def board_poses(
    count: int, rng: np.random.Generator, board: Checkerboard
) -> list[tuple[FloatArray, FloatArray]]:
    """Varied board poses filling much of a 60-degree view (tilts up to ~30 deg, 0.3-0.5 m)."""
    poses = []
    size = np.array([board.squares[0] * board.square_m, board.squares[1] * board.square_m, 0.0])
    for _ in range(count):
        ax, ay, az = rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5), rng.uniform(-0.3, 0.3)
        r = _rot_xyz(ax, ay, az)
        centre = np.array(
            [rng.uniform(-0.05, 0.05), rng.uniform(-0.04, 0.04), rng.uniform(0.3, 0.5)]
        )
        t = centre - r @ (size / 2)
        poses.append((r, t))
    return poses


def _rot_xyz(ax: float, ay: float, az: float) -> FloatArray:
    cx, sx, cy, sy, cz, sz = np.cos(ax), np.sin(ax), np.cos(ay), np.sin(ay), np.cos(az), np.sin(az)
    rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    out: FloatArray = rz @ ry @ rx
    return out
