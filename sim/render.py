"""The laser-image renderer: what the MAS camera sees of the laser line on the simulated terrain.

The laser sheet (a 60 degree fan in the sensor head's laser plane) is ray-cast against the
heightmap with occlusion from the camera's viewpoint (``sim.laser_raycast``), projected through
the same camera model the MAS triangulates with (``mas.perception.geometry.SensorHead``,
intrinsics and distortion), and drawn as a Gaussian profile across the line, saturating at 255,
over an illuminated, noisy background with optional glare (scenario table ``[render]``).

Each frame also returns the ground-truth row of the line centre in every column (NaN where no
line is drawn) and the visible laser points in {B}, so tests can score the extractor and the
triangulation against the truth.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from common import jit
from mas.perception.geometry import DEFAULT_LASER_ORIGIN_M, SensorHead, default_sensor_head
from sim import kernels
from sim.heightmap import Heightmap
from sim.laser_raycast import march, visible_from
from sim.vehicle import VehicleState
from vehicle.frames import rotation

FloatArray = NDArray[np.float64]

_MAX_GAP_M = 0.03  # neighbouring hits farther apart than this are not joined into one line
_FINE_STEP_M = 0.02
_POOL_FRAMES = 16  # noisy backgrounds drawn ahead
_POOL_BYTES = 8 << 20


@dataclass(frozen=True)
class Glare:
    """A bright patch in the image: a sun blob, or a band (a reflection, the sky at the top)."""

    kind: Literal["blob", "band"] = field(default="blob", metadata={"help": "blob or band"})
    col_px: float = field(default=160.0, metadata={"help": "centre column"})
    row_px: float = field(default=60.0, metadata={"help": "centre row"})
    radius_px: float = field(
        default=25.0, metadata={"gt": 0, "le": 5000, "help": "Gaussian radius (sigma)"}
    )
    peak: float = field(
        default=150.0, metadata={"ge": 0, "le": 1000, "help": "grey levels above ambient"}
    )
    angle_deg: float = field(default=0.0, metadata={"help": "band direction, 0 = horizontal"})


@dataclass(frozen=True)
class RenderConditions:
    """Scenario table ``[render]``: the camera-image conditions."""

    ambient: float = field(
        default=0.3, metadata={"ge": 0, "le": 1, "help": "background level, 0..1 of full scale"}
    )
    noise_std: float = field(
        default=4.0, metadata={"ge": 0, "le": 64, "help": "sensor noise, grey levels"}
    )
    laser_peak: float = field(
        default=200.0,
        metadata={"ge": 0, "le": 2000, "help": "line peak above ambient at the nominal range"},
    )
    line_sigma_px: float = field(
        default=1.2, metadata={"ge": 0.5, "le": 10, "help": "Gaussian width across the line"}
    )
    speckle: float = field(
        default=0.05,
        metadata={"ge": 0, "le": 1, "help": "relative intensity jitter along the line"},
    )
    width_px: int = field(default=320, metadata={"ge": 16, "le": 4096})
    height_px: int = field(default=240, metadata={"ge": 16, "le": 4096})
    fan_deg: float = field(default=60.0, metadata={"gt": 0, "lt": 180, "help": "laser fan angle"})
    rays: int = field(default=161, metadata={"ge": 8, "le": 4096, "help": "rays across the fan"})
    max_range_m: float = field(default=4.0, metadata={"gt": 0, "le": 50})
    glare: tuple[Glare, ...] = ()


@dataclass(frozen=True)
class RenderedFrame:
    image: NDArray[np.uint8]  # (height, width) grey levels
    truth_rows: FloatArray  # (width,) row of the line centre per column, NaN where none
    points_b: FloatArray  # (rays, 3) visible laser points in {B}, NaN rows where none


class LaserRenderer:
    """Renders the sensor head's view for a vehicle pose. Build once per scenario."""

    def __init__(
        self,
        terrain: Heightmap,
        conditions: RenderConditions | None = None,
        head: SensorHead | None = None,
        *,
        laser_origin_b: tuple[float, float, float] = DEFAULT_LASER_ORIGIN_M,
        seed: int = 0,
    ) -> None:
        jit.warm_up("sim.kernels")  # the ray march: compiled now, not in the first frame
        self.terrain = terrain
        self.conditions = c = conditions or RenderConditions()
        self.head = head or default_sensor_head(c.width_px, c.height_px)
        k = self.head.intrinsics
        if (k.width_px, k.height_px) != (c.width_px, c.height_px):
            raise ValueError(
                f"render: the camera model is {k.width_px}x{k.height_px} but width_px x height_px "
                f"is {c.width_px}x{c.height_px}; make them agree"
            )
        self._origin_b, self._dirs_b = _fan_in_plane(self.head, laser_origin_b, c.fan_deg, c.rays)
        self._camera_b = self.head.extrinsics.t()
        # nominal range and incidence: flat ground under the level vehicle, centre ray
        centre = self._dirs_b[c.rays // 2]
        self._d_ref = (
            -self._origin_b[2] / centre[2] if centre[2] < 0 else float(np.linalg.norm(centre))
        )
        self._cos_ref = max(-float(centre[2]), 0.05)
        self._pool, self._rng = _noise_pool(c, seed)
        half = max(2, math.ceil(3.5 * c.line_sigma_px))
        self._window = np.arange(-half + 1, half + 1)
        self._coef = -0.5 / c.line_sigma_px**2
        self._size = np.array([c.width_px, c.height_px, _MAX_GAP_M], dtype=np.float64)
        self._geometry_pose: tuple[float, ...] | None = None
        self._geometry_head: SensorHead | None = None
        self._geometry: tuple[Any, ...] = ()

    def render(self, state: VehicleState) -> RenderedFrame:
        """The camera frame with the vehicle at ``state`` (its x, y, z, yaw, roll, pitch)."""
        pose = (state.x_m, state.y_m, state.z_m, state.yaw_rad, state.roll_rad, state.pitch_rad)
        if pose != self._geometry_pose or self.head is not self._geometry_head:
            # recomputed unless the vehicle stands exactly still: then it sees the same line
            self._geometry = self._line_geometry(state)
            self._geometry_pose, self._geometry_head = pose, self.head
        cols, rows, gain, ok, points_b = self._geometry
        image, truth = self._draw(cols, rows, gain, ok, points_b)  # fresh noise every frame
        return RenderedFrame(image, truth, points_b.copy())

    def _line_geometry(
        self, state: VehicleState
    ) -> tuple[FloatArray, FloatArray, FloatArray, NDArray[np.bool_], FloatArray]:
        """Where the visible laser hits land in the image, and how bright (a function of the
        pose alone): columns, rows, gain, drawable, the points in {B}."""
        c = self.conditions
        r_wb = rotation(state.roll_rad, state.pitch_rad, state.yaw_rad)
        origin_w = state.position_w
        o_w = self._origin_b @ r_wb.T + origin_w
        dirs_w = self._dirs_b @ r_wb.T
        t, approach = march(self.terrain, o_w, dirs_w, c.max_range_m, _FINE_STEP_M)
        hits_w = o_w + t[:, None] * dirs_w
        cam_w = self._camera_b @ r_wb.T + origin_w
        seen = np.isfinite(t) & visible_from(self.terrain, cam_w, hits_w, _FINE_STEP_M)
        points_b = (hits_w - origin_w) @ r_wb
        points_b[~seen] = np.nan
        cols, rows, inside = self.head.project(points_b)
        # brightness: range falloff and (approximately) Lambertian incidence, nominal = 1
        with np.errstate(divide="ignore", invalid="ignore"):
            gain = (self._d_ref / t) ** 2 * np.fmax(approach, 0.05) / self._cos_ref
        gain = np.fmin(gain, 3.0)  # >= 0 or NaN: only NaN needs a value (nan_to_num is slow)
        gain[np.isnan(gain)] = 1.0
        return cols, rows, gain, seen & inside, points_b

    def _background(self) -> NDArray[np.uint8]:
        """One of the pooled noisy backgrounds, drawn from the renderer's generator."""
        n = self._pool.shape[0]
        img: NDArray[np.uint8] = self._pool[int(self._rng.integers(0, n)) if n > 1 else 0]
        return img

    def _draw(
        self,
        cols: FloatArray,
        rows: FloatArray,
        gain: FloatArray,
        ok: NDArray[np.bool_],
        points_b: FloatArray,
    ) -> tuple[NDArray[np.uint8], FloatArray]:
        c = self.conditions
        w = c.width_px
        base = self._background()
        img = base.copy()
        truth = np.full(w, np.nan)
        # the line's pieces inside the image, the brightest per column (sim.kernels)
        ec, er, ep = kernels.line_pieces(cols, rows, gain, ok, points_b, self._size)
        if ec.size == 0:
            return img, truth
        ep = ep * c.laser_peak
        if c.speckle > 0:
            ep = ep * np.fmax(1.0 + c.speckle * self._rng.standard_normal(ep.size), 0.0)
        kernels.draw_pieces(img, base, truth, ec, er, ep, self._window, self._coef)
        return img, truth


_POOLS: dict[tuple[RenderConditions, int], tuple[NDArray[np.uint8], Mapping[str, Any]]] = {}
_POOLS_KEPT = 4


def _noise_pool(c: RenderConditions, seed: int) -> tuple[NDArray[np.uint8], np.random.Generator]:
    """The pool of noisy backgrounds and the generator as it stands after drawing them.

    A pool is drawn once: a frame costs one copy of a random member instead of a fresh
    Gaussian field (frames repeat their noise only among the pool). The few latest pools are
    kept with the generator's state after the draw, so the next renderer of the same
    conditions and seed (another mode of a scenario in a batch) starts exactly where a fresh
    draw would leave it, without the 20-40 ms of drawing."""
    key = (c, seed)
    kept = _POOLS.get(key)
    if kept is None:
        rng = np.random.default_rng([seed, 0x4E4D])
        base = _background(c).astype(np.float64)
        h, w = c.height_px, c.width_px
        members = max(1, min(_POOL_FRAMES, _POOL_BYTES // (h * w))) if c.noise_std > 0 else 1
        drawn = base[None] + rng.standard_normal((members, h, w)) * c.noise_std
        pool = np.clip(np.rint(drawn), 0, 255).astype(np.uint8)
        pool.setflags(write=False)  # shared by renderers: frames copy a member
        kept = (pool, rng.bit_generator.state)
        if len(_POOLS) >= _POOLS_KEPT:
            del _POOLS[next(iter(_POOLS))]
        _POOLS[key] = kept
    rng = np.random.default_rng([seed, 0x4E4D])
    rng.bit_generator.state = kept[1]
    return kept[0], rng


def _background(c: RenderConditions) -> NDArray[np.int16]:
    """Ambient light with a mild lens vignette, plus the glare patches, in grey levels."""
    h, w = c.height_px, c.width_px
    rr, cc = np.mgrid[0:h, 0:w].astype(np.float64)
    r2 = ((cc - (w - 1) / 2) / (w / 2)) ** 2 + ((rr - (h - 1) / 2) / (w / 2)) ** 2
    base = 255.0 * c.ambient * (1.0 - 0.2 * r2)
    for g in c.glare:
        if g.kind == "blob":
            d2 = (cc - g.col_px) ** 2 + (rr - g.row_px) ** 2
        else:
            a = math.radians(g.angle_deg)
            d = -(cc - g.col_px) * math.sin(a) + (rr - g.row_px) * math.cos(a)
            d2 = d * d
        base += g.peak * np.exp(-0.5 * d2 / (g.radius_px * g.radius_px))
    out: NDArray[np.int16] = np.rint(np.clip(base, 0, 4000)).astype(np.int16)
    return out


def _fan_in_plane(
    head: SensorHead, origin_b: tuple[float, float, float], fan_deg: float, rays: int
) -> tuple[FloatArray, FloatArray]:
    """The emitter on the head's laser plane: origin (projected onto the plane) and unit ray
    directions spread over ``fan_deg`` about the plane's forward direction, ordered right to left."""
    n, d = head.laser_plane_b()
    o = np.asarray(origin_b, dtype=np.float64)
    o = o - (float(n @ o) - d) * n
    across = np.array([0.0, 1.0, 0.0]) - n[1] * n
    if np.linalg.norm(across) < 1e-6:
        raise ValueError("render: the laser plane contains no sideways direction; check the head")
    across /= np.linalg.norm(across)
    central = np.cross(across, n)
    if central[0] < 0:
        central = -central
    half = math.radians(fan_deg) / 2.0
    ang = np.linspace(-half, half, rays)
    dirs = np.cos(ang)[:, None] * central + np.sin(ang)[:, None] * across
    return o, dirs
