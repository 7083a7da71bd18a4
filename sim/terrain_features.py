"""Built-in terrain features: a small vocabulary for writing scenario terrain by hand.

Each feature is a frozen dataclass (validated by common.config like any config section) whose
``heights(gx, gy, rng)`` returns the height it adds at world grid coordinates. Features are summed
in the order written, on top of a heightmap file or a flat base (docs/sim.md has the reference).

Directions: ``heading_deg`` is the direction of travel across the feature, CCW from world +X.
"Left" is 90 degrees CCW from the heading, so a side slope with positive ``slope_deg`` lifts the
left side of a vehicle that drives along the heading (positive roll in the shared convention).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from common.config import ConfigError, from_mapping

FloatArray = NDArray[np.float64]

_HELP_START = "world (x, y) where the feature begins, on its centre line"
_HELP_HEADING = "direction of travel across the feature, degrees CCW from world +X"
_HELP_WIDTH = "lateral extent across the heading, centred on start_m (0 = unlimited)"


def _frame(
    gx: FloatArray, gy: FloatArray, start: tuple[float, float], heading_deg: float
) -> tuple[FloatArray, FloatArray]:
    """(s, l): distance along the heading from ``start`` and lateral offset (left positive)."""
    h = math.radians(heading_deg)
    c, s = math.cos(h), math.sin(h)
    dx, dy = gx - start[0], gy - start[1]
    return dx * c + dy * s, -dx * s + dy * c


def _smoothstep(t: FloatArray) -> FloatArray:
    t = np.clip(t, 0.0, 1.0)
    out: FloatArray = t * t * (3.0 - 2.0 * t)
    return out


def _lateral_mask(lat: FloatArray, width_m: float) -> FloatArray:
    if width_m <= 0:
        return np.ones_like(lat)
    return (np.abs(lat) <= width_m / 2.0).astype(np.float64)


def _soft_ramp(x: FloatArray, r: float) -> FloatArray:
    """max(0, x) with its kink rounded into a parabola over [-r/2, r/2] (constant curvature)."""
    if r <= 0:
        return np.maximum(x, 0.0)
    h = r / 2.0
    out: FloatArray = np.where(x <= -h, 0.0, np.where(x >= h, x, (x + h) ** 2 / (2.0 * r)))
    return out


@dataclass(frozen=True)
class Ramp:
    """A planar incline of ``length_m`` along the heading, then a plateau at the top (or bottom).

    ``round_m`` rounds the foot and the crest: the slope changes linearly over ``round_m``
    centred on each kink (a parabolic arc), so the plane between and the total rise are
    unchanged. Real hills are rounded; a sharp crest hides the ground beyond from any sensor
    that looks ahead at a fixed angle while the vehicle is still pitched up on the incline.
    """

    start_m: tuple[float, float] = field(metadata={"help": _HELP_START})
    length_m: float = field(metadata={"gt": 0, "le": 1000, "help": "horizontal length"})
    heading_deg: float = field(default=0.0, metadata={"help": _HELP_HEADING})
    slope_deg: float | None = field(
        default=None,
        metadata={"gt": -80, "lt": 80, "help": "incline, positive = uphill along the heading"},
    )
    rise_m: float | None = field(
        default=None, metadata={"help": "height change over the length (instead of slope_deg)"}
    )
    width_m: float = field(default=0.0, metadata={"ge": 0, "help": _HELP_WIDTH})
    round_m: float = field(
        default=0.0,
        metadata={
            "ge": 0,
            "le": 100,
            "help": "length over which the foot and the crest are rounded (0 = sharp)",
        },
    )

    def __post_init__(self) -> None:
        if (self.slope_deg is None) == (self.rise_m is None):
            raise ValueError("slope_deg: give exactly one of slope_deg or rise_m; remove the other")
        if self.round_m > self.length_m:
            raise ValueError(
                "round_m: must not exceed length_m (the foot and crest roundings would overlap); "
                "shorten round_m"
            )

    @property
    def rise(self) -> float:
        if self.rise_m is not None:
            return self.rise_m
        assert self.slope_deg is not None
        return self.length_m * math.tan(math.radians(self.slope_deg))

    def heights(self, gx: FloatArray, gy: FloatArray, rng: np.random.Generator) -> FloatArray:
        s, lat = _frame(gx, gy, self.start_m, self.heading_deg)
        if self.round_m > 0:
            r = self.round_m
            along = (_soft_ramp(s, r) - _soft_ramp(s - self.length_m, r)) / self.length_m
        else:
            along = np.clip(s / self.length_m, 0.0, 1.0)
        out: FloatArray = self.rise * along * _lateral_mask(lat, self.width_m)
        return out


@dataclass(frozen=True)
class SideSlope:
    """Ground tilted across the heading over ``length_m``, blended in and out over ``transition_m``.

    The height is tan(slope) times the lateral offset from the centre line (left positive), so
    the centre line stays at the base height and a vehicle on it rolls by ``slope_deg``.
    """

    start_m: tuple[float, float] = field(metadata={"help": _HELP_START})
    length_m: float = field(metadata={"gt": 0, "le": 1000, "help": "length at the full slope"})
    slope_deg: float = field(
        metadata={"gt": -80, "lt": 80, "help": "cross slope, positive = left side up"}
    )
    heading_deg: float = field(default=0.0, metadata={"help": _HELP_HEADING})
    transition_m: float = field(
        default=1.0,
        metadata={"ge": 0, "le": 100, "help": "blend length before and after the full slope"},
    )
    width_m: float = field(default=0.0, metadata={"ge": 0, "help": _HELP_WIDTH})

    def heights(self, gx: FloatArray, gy: FloatArray, rng: np.random.Generator) -> FloatArray:
        s, lat = _frame(gx, gy, self.start_m, self.heading_deg)
        if self.transition_m > 0:
            env = _smoothstep((s + self.transition_m) / self.transition_m) * _smoothstep(
                (self.length_m + self.transition_m - s) / self.transition_m
            )
        else:
            env = ((s >= 0) & (s <= self.length_m)).astype(np.float64)
        if self.width_m > 0:
            lat = np.clip(lat, -self.width_m / 2.0, self.width_m / 2.0)
        out: FloatArray = math.tan(math.radians(self.slope_deg)) * lat * env
        return out


@dataclass(frozen=True)
class Step:
    """A step of ``height_m`` (negative = down) across the heading, rising over ``edge_m``."""

    start_m: tuple[float, float] = field(metadata={"help": _HELP_START})
    height_m: float = field(metadata={"ge": -5, "le": 5, "help": "step height, negative = down"})
    heading_deg: float = field(default=0.0, metadata={"help": _HELP_HEADING})
    edge_m: float = field(
        default=0.02, metadata={"gt": 0, "le": 10, "help": "horizontal run of the step face"}
    )
    width_m: float = field(default=0.0, metadata={"ge": 0, "help": _HELP_WIDTH})

    def heights(self, gx: FloatArray, gy: FloatArray, rng: np.random.Generator) -> FloatArray:
        s, lat = _frame(gx, gy, self.start_m, self.heading_deg)
        out: FloatArray = (
            self.height_m * np.clip(s / self.edge_m, 0.0, 1.0) * _lateral_mask(lat, self.width_m)
        )
        return out


@dataclass(frozen=True)
class Ditch:
    """A trench across the heading: ``width_m`` wide at the top, ``depth_m`` deep, sloped walls."""

    start_m: tuple[float, float] = field(metadata={"help": "world (x, y) of the near edge"})
    width_m: float = field(metadata={"gt": 0, "le": 100, "help": "top width along the heading"})
    depth_m: float = field(metadata={"gt": 0, "le": 10, "help": "depth below the surroundings"})
    heading_deg: float = field(default=0.0, metadata={"help": _HELP_HEADING})
    wall_deg: float = field(
        default=60.0, metadata={"gt": 0, "lt": 90, "help": "wall slope from horizontal"}
    )
    length_m: float = field(
        default=0.0, metadata={"ge": 0, "help": "lateral extent, centred (0 = unlimited)"}
    )

    def heights(self, gx: FloatArray, gy: FloatArray, rng: np.random.Generator) -> FloatArray:
        s, lat = _frame(gx, gy, self.start_m, self.heading_deg)
        edge = np.minimum(s, self.width_m - s)  # distance in from the nearer edge
        depth = np.clip(edge * math.tan(math.radians(self.wall_deg)), 0.0, self.depth_m)
        out: FloatArray = -depth * _lateral_mask(lat, self.length_m)
        return out


@dataclass(frozen=True)
class Bump:
    """A smooth hill (or hollow, with negative height): a cosine bell of ``radius_m``."""

    center_m: tuple[float, float] = field(metadata={"help": "world (x, y) of the top"})
    radius_m: float = field(
        metadata={"gt": 0, "le": 1000, "help": "radius where it meets the base"}
    )
    height_m: float = field(metadata={"ge": -10, "le": 10, "help": "height, negative = hollow"})
    radius_y_m: float | None = field(
        default=None, metadata={"gt": 0, "help": "second radius for an elongated bump"}
    )
    yaw_deg: float = field(default=0.0, metadata={"help": "direction of radius_m, CCW from +X"})

    def heights(self, gx: FloatArray, gy: FloatArray, rng: np.random.Generator) -> FloatArray:
        rho = _elliptic_radius(gx, gy, self)
        out: FloatArray = self.height_m * 0.5 * (1.0 + np.cos(np.pi * np.minimum(rho, 1.0)))
        return out


@dataclass(frozen=True)
class Rock:
    """A rock: half an ellipsoid, steep-sided at its rim, of ``height_m`` and ``radius_m``."""

    center_m: tuple[float, float] = field(metadata={"help": "world (x, y) of the top"})
    radius_m: float = field(metadata={"gt": 0, "le": 10, "help": "footprint radius"})
    height_m: float = field(metadata={"gt": 0, "le": 5, "help": "height above the ground"})
    radius_y_m: float | None = field(
        default=None, metadata={"gt": 0, "help": "second footprint radius"}
    )
    yaw_deg: float = field(default=0.0, metadata={"help": "direction of radius_m, CCW from +X"})

    def heights(self, gx: FloatArray, gy: FloatArray, rng: np.random.Generator) -> FloatArray:
        rho = _elliptic_radius(gx, gy, self)
        out: FloatArray = self.height_m * np.sqrt(np.clip(1.0 - rho * rho, 0.0, 1.0))
        return out


@dataclass(frozen=True)
class RockField:
    """``count`` rocks at seeded random places in a rectangle; overlapping rocks merge (max)."""

    center_m: tuple[float, float] = field(metadata={"help": "world (x, y) of the field centre"})
    size_m: tuple[float, float] = field(metadata={"help": "field extent along and across yaw"})
    count: int = field(metadata={"ge": 1, "le": 10000, "help": "number of rocks"})
    radius_m: tuple[float, float] = field(
        default=(0.05, 0.15), metadata={"help": "[min, max] rock radius"}
    )
    height_m: tuple[float, float] = field(
        default=(0.03, 0.10), metadata={"help": "[min, max] rock height"}
    )
    yaw_deg: float = field(default=0.0, metadata={"help": "direction of size_m[0], CCW from +X"})
    seed: int | None = field(
        default=None, metadata={"ge": 0, "help": "placement seed (default: the scenario seed)"}
    )

    def __post_init__(self) -> None:
        for name in ("size_m", "radius_m", "height_m"):
            lo, hi = getattr(self, name)
            if name == "size_m" and not (lo > 0 and hi > 0):
                raise ValueError(f"{name}: both extents must be positive; fix the values")
            if name != "size_m" and not (0 < lo <= hi):
                raise ValueError(f"{name}: expected 0 < min <= max; give [min, max]")

    def heights(self, gx: FloatArray, gy: FloatArray, rng: np.random.Generator) -> FloatArray:
        r = rng if self.seed is None else np.random.default_rng(self.seed)
        u = (r.random(self.count) - 0.5) * self.size_m[0]
        v = (r.random(self.count) - 0.5) * self.size_m[1]
        radii = r.uniform(*self.radius_m, self.count)
        heights = r.uniform(*self.height_m, self.count)
        yaw = math.radians(self.yaw_deg)
        cx = self.center_m[0] + u * math.cos(yaw) - v * math.sin(yaw)
        cy = self.center_m[1] + u * math.sin(yaw) + v * math.cos(yaw)
        out = np.zeros_like(gx)
        for x, y, rad, h in zip(cx, cy, radii, heights, strict=True):
            rock = Rock((float(x), float(y)), float(rad), float(h))
            out = np.maximum(out, rock.heights(gx, gy, r))
        return out


@dataclass(frozen=True)
class Noise:
    """Smooth random roughness: Gaussian-filtered white noise of RMS ``amplitude_m``."""

    amplitude_m: float = field(metadata={"gt": 0, "le": 1, "help": "RMS height"})
    wavelength_m: float = field(
        default=0.3, metadata={"gt": 0, "le": 100, "help": "correlation length"}
    )
    seed: int | None = field(
        default=None, metadata={"ge": 0, "help": "noise seed (default: the scenario seed)"}
    )

    def heights(self, gx: FloatArray, gy: FloatArray, rng: np.random.Generator) -> FloatArray:
        r = rng if self.seed is None else np.random.default_rng(self.seed)
        ny, nx = gx.shape
        res = float(gx[0, 1] - gx[0, 0]) if nx > 1 else 1.0
        white = r.standard_normal((ny, nx))
        sigma = self.wavelength_m / (2.0 * math.pi)  # Gaussian filter width in metres
        fy = np.fft.fftfreq(ny, d=res)[:, None]
        fx = np.fft.rfftfreq(nx, d=res)[None, :]
        gain = np.exp(-2.0 * (math.pi * sigma) ** 2 * (fx * fx + fy * fy))
        smooth = np.fft.irfft2(np.fft.rfft2(white) * gain, s=(ny, nx))
        std = float(smooth.std())
        out: FloatArray = smooth * (self.amplitude_m / std) if std > 0 else smooth
        return out


def _elliptic_radius(gx: FloatArray, gy: FloatArray, f: Bump | Rock) -> FloatArray:
    """Normalised radius from the centre of an elliptical footprint (1 on its rim)."""
    u, v = _frame(gx, gy, f.center_m, f.yaw_deg)
    ry = f.radius_y_m if f.radius_y_m is not None else f.radius_m
    out: FloatArray = np.sqrt((u / f.radius_m) ** 2 + (v / ry) ** 2)
    return out


Feature = Ramp | SideSlope | Step | Ditch | Bump | Rock | RockField | Noise

FEATURE_KINDS: dict[str, type[Any]] = {
    "ramp": Ramp,
    "side_slope": SideSlope,
    "step": Step,
    "ditch": Ditch,
    "bump": Bump,
    "rock": Rock,
    "rock_field": RockField,
    "noise": Noise,
}


def check_required(cls: type[Any], data: Mapping[str, Any], source: str, prefix: str) -> None:
    """A missing required key gets a ConfigError naming it (a bare dataclass would only say
    'missing argument'). Unknown keys are left to from_mapping, whose message explains them."""
    names = {f.name for f in dataclasses.fields(cls)}
    if any(k not in names for k in data):
        return
    for f in dataclasses.fields(cls):
        required = f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
        if required and f.name not in data:
            raise ConfigError(source, f"{prefix}.{f.name}", "missing", f"add {f.name} = ...")


def parse_feature(data: Any, source: str, key: str) -> Feature:
    """One ``[[terrain.feature]]`` table into its dataclass, errors naming ``key``."""
    if not isinstance(data, Mapping):
        raise ConfigError(source, key, "expected a table", "write it as [[terrain.feature]]")
    kind = data.get("kind")
    if kind not in FEATURE_KINDS:
        raise ConfigError(
            source,
            f"{key}.kind",
            f"expected one of {', '.join(map(repr, FEATURE_KINDS))}, got {kind!r}",
            'set kind = "ramp" or another feature from docs/sim.md',
        )
    rest = {k: v for k, v in data.items() if k != "kind"}
    check_required(FEATURE_KINDS[kind], rest, source, key)
    feature: Feature = from_mapping(FEATURE_KINDS[kind], rest, source=source, prefix=key)
    return feature


def feature_heights(
    features: tuple[Feature, ...], gx: FloatArray, gy: FloatArray, seed: int
) -> FloatArray:
    """The summed heights of ``features`` on a grid; seeded features use ``seed`` by default."""
    rng = np.random.default_rng([seed, 0x7E77A1])
    total = np.zeros_like(gx, dtype=np.float64)
    for f in features:
        total += f.heights(gx, gy, rng)
    return total
