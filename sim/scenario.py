"""Scenario files (DESIGN.md §6): terrain, vehicle, operator script, faults and image conditions.

``load_scenario(path)`` reads and validates a TOML scenario; paths inside it are relative to the
file. Every problem is a :class:`common.config.ConfigError` naming the file and the dotted key,
with what was expected and how to fix it. ``scenario_from_mapping`` builds one from an in-memory
table (the random families use it).

Besides the contract keys, a scenario may use built-in terrain features (``[[terrain.feature]]``,
see sim.terrain_features and docs/sim.md) on top of, or instead of, a heightmap file, and the
optional tables ``[motor]`` (sim.vehicle.MotorModel) and ``[inclinometer]``
(sim.tilt_sensor.InclinometerModel).
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any, Literal

import numpy as np

from common.config import ConfigError, from_mapping, load_toml
from rcs.input.script import OperatorStep
from sim.heightmap import Heightmap
from sim.render import RenderConditions
from sim.terrain_features import Feature, check_required, feature_heights, parse_feature
from sim.tilt_sensor import InclinometerModel
from sim.vehicle import MotorModel
from vehicle import VehicleParams
from vehicle.pose import track_sample_offsets

FaultKind = Literal["camera_stall", "imu_unplug", "link_drop"]
FAULT_KINDS: tuple[str, ...] = ("camera_stall", "imu_unplug", "link_drop")

_MAX_CELLS = 16_000_000  # 128 MB of float64: far beyond any sensible scenario


@dataclass(frozen=True)
class StartPose:
    x_m: float = 0.0
    y_m: float = 0.0
    yaw_deg: float = field(default=0.0, metadata={"help": "heading, CCW from world +X"})


@dataclass(frozen=True)
class FaultSpec:
    """An injected fault: active from ``t_s`` for ``duration_s``."""

    t_s: float = field(metadata={"ge": 0, "help": "start time"})
    kind: FaultKind = field(metadata={"help": "camera_stall | imu_unplug | link_drop"})
    duration_s: float = field(metadata={"gt": 0, "help": "how long it lasts"})

    def active(self, t_s: float) -> bool:
        return self.t_s <= t_s < self.t_s + self.duration_s


@dataclass(frozen=True)
class TerrainSpec:
    """The ``[terrain]`` table as written (resolved into a Heightmap by the loader)."""

    heightmap: str | None = field(default=None, metadata={"help": ".npy file, relative path"})
    resolution_m: float | None = field(
        default=None, metadata={"gt": 0, "le": 1, "help": "cell spacing"}
    )
    origin_m: tuple[float, float] | None = field(
        default=None, metadata={"help": "world (x, y) of the centre of cell [0, 0]"}
    )
    size_m: tuple[float, float] | None = field(
        default=None, metadata={"help": "map extent (x, y) when there is no heightmap file"}
    )
    base_height_m: float = field(default=0.0, metadata={"help": "flat base without a heightmap"})
    feature: tuple[Any, ...] = ()


@dataclass(frozen=True)
class _ScenarioFile:
    """The whole file, for key validation by common.config."""

    duration_s: float = field(metadata={"gt": 0, "le": 36000, "help": "simulated run length"})
    terrain: TerrainSpec = field(metadata={"help": "the ground"})
    name: str = ""
    seed: int = field(default=0, metadata={"ge": 0, "help": "noise seed"})
    vehicle: VehicleParams = field(default_factory=VehicleParams)
    start: StartPose = field(default_factory=StartPose)
    render: RenderConditions = field(default_factory=RenderConditions)
    motor: MotorModel = field(default_factory=MotorModel)
    inclinometer: InclinometerModel = field(default_factory=InclinometerModel)
    operator: tuple[OperatorStep, ...] = ()
    fault: tuple[FaultSpec, ...] = ()


@dataclass(frozen=True)
class Scenario:
    """A validated scenario, ready to drive."""

    name: str
    duration_s: float
    seed: int
    vehicle: VehicleParams
    start: StartPose
    terrain: Heightmap
    render: RenderConditions
    motor: MotorModel
    inclinometer: InclinometerModel
    operator: tuple[OperatorStep, ...]
    faults: tuple[FaultSpec, ...]
    features: tuple[Feature, ...] = ()
    source: str = "<scenario>"

    @cached_property
    def _operator_times(self) -> tuple[float, ...]:
        return tuple(s.t_s for s in self.operator)

    def operator_at(self, t_s: float) -> OperatorStep | None:
        """The operator's step in force at ``t_s`` (None before the first one: hands off)."""
        i = bisect.bisect_right(self._operator_times, t_s + 1e-9) - 1
        return self.operator[i] if i >= 0 else None

    def faults_at(self, t_s: float) -> frozenset[str]:
        return frozenset(f.kind for f in self.faults if f.active(t_s))


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file."""
    p = Path(path)
    data = load_toml(p)
    return scenario_from_mapping(data, base_dir=p.parent, source=str(p), default_name=p.stem)


def scenario_from_mapping(
    data: Mapping[str, Any],
    *,
    base_dir: Path | None = None,
    source: str = "<scenario>",
    default_name: str = "scenario",
) -> Scenario:
    """Build a scenario from a parsed TOML table (paths relative to ``base_dir``)."""
    for key in ("duration_s", "terrain"):
        if key not in data:
            raise ConfigError(
                source,
                key,
                "missing",
                "add duration_s = <seconds>"
                if key == "duration_s"
                else "add a [terrain] table (heightmap file or size_m + features)",
            )
    _require_fields(data, source)
    f = from_mapping(_ScenarioFile, data, source=source)
    steps = f.operator
    for i in range(1, len(steps)):
        if steps[i].t_s <= steps[i - 1].t_s:
            raise ConfigError(
                source,
                f"operator[{i}].t_s",
                f"expected times in increasing order, got {steps[i].t_s} after {steps[i - 1].t_s}",
                "sort the [[operator]] steps by t_s",
            )
    for i, s in enumerate(steps):
        if s.t_s < 0:
            raise ConfigError(source, f"operator[{i}].t_s", "expected t_s >= 0", "use t_s >= 0")
    features = tuple(
        parse_feature(raw, source, f"terrain.feature[{i}]")
        for i, raw in enumerate(f.terrain.feature)
    )
    terrain = _build_terrain(f.terrain, features, f.seed, base_dir, source)
    _check_start(terrain, f.vehicle, f.start, source)
    return Scenario(
        name=f.name or default_name,
        duration_s=f.duration_s,
        seed=f.seed,
        vehicle=f.vehicle,
        start=f.start,
        terrain=terrain,
        render=f.render,
        motor=f.motor,
        inclinometer=f.inclinometer,
        operator=steps,
        faults=f.fault,
        features=features,
        source=source,
    )


def _require_fields(data: Mapping[str, Any], source: str) -> None:
    for table, cls in (("operator", OperatorStep), ("fault", FaultSpec)):
        items = data.get(table, ())
        if isinstance(items, list):
            for i, item in enumerate(items):
                if isinstance(item, Mapping):
                    check_required(cls, item, source, f"{table}[{i}]")


def _build_terrain(
    spec: TerrainSpec,
    features: tuple[Feature, ...],
    seed: int,
    base_dir: Path | None,
    source: str,
) -> Heightmap:
    if spec.resolution_m is None and spec.heightmap is not None:
        raise ConfigError(
            source, "terrain.resolution_m", "missing", "add resolution_m = <cell size in m>"
        )
    if spec.heightmap is not None:
        if spec.size_m is not None:
            raise ConfigError(
                source,
                "terrain.size_m",
                "not allowed with a heightmap file (the file sets the extent)",
                "remove size_m, or remove heightmap to build the terrain from features",
            )
        if spec.origin_m is None:
            raise ConfigError(
                source, "terrain.origin_m", "missing", "add origin_m = [x, y] of cell [0, 0]"
            )
        heights = _load_heights(spec.heightmap, base_dir, source)
        origin = spec.origin_m
    else:
        if spec.size_m is None or spec.resolution_m is None:
            raise ConfigError(
                source,
                "terrain.heightmap",
                "missing (and no size_m + resolution_m for a feature-built map)",
                'add heightmap = "file.npy", or size_m = [x, y] and resolution_m',
            )
        sx, sy = spec.size_m
        if not (sx > 0 and sy > 0):
            raise ConfigError(
                source,
                "terrain.size_m",
                f"expected two positive extents, got {list(spec.size_m)}",
                "fix the values",
            )
        nx = round(sx / spec.resolution_m) + 1
        ny = round(sy / spec.resolution_m) + 1
        if nx * ny > _MAX_CELLS:
            raise ConfigError(
                source,
                "terrain.size_m",
                f"{nx} x {ny} cells is too many (at most {_MAX_CELLS})",
                "use a smaller map or a coarser resolution_m",
            )
        origin = spec.origin_m if spec.origin_m is not None else (-1.0, -sy / 2.0)
        heights = np.full((ny, nx), float(spec.base_height_m))
    assert spec.resolution_m is not None
    hm = Heightmap(heights, spec.resolution_m, (float(origin[0]), float(origin[1])))
    if features:
        gx, gy = hm.grid()
        added = feature_heights(features, gx, gy, seed)
        if not np.isfinite(added).all():
            raise ConfigError(
                source, "terrain.feature", "a feature gives non-finite heights", "check its values"
            )
        hm = Heightmap(heights + added, spec.resolution_m, hm.origin_m)
    return hm


def _load_heights(name: str, base_dir: Path | None, source: str) -> np.ndarray:
    path = Path(name) if base_dir is None or Path(name).is_absolute() else base_dir / name
    key = "terrain.heightmap"
    try:
        arr = np.load(path, allow_pickle=False)
    except FileNotFoundError:
        raise ConfigError(
            source,
            key,
            f"file {str(path)!r} not found",
            "check the path (relative to the scenario file)",
        ) from None
    except (OSError, ValueError) as e:
        raise ConfigError(
            source,
            key,
            f"cannot read {str(path)!r} as a .npy array ({e})",
            "save it with numpy.save",
        ) from None
    if not isinstance(arr, np.ndarray) or arr.ndim != 2 or min(arr.shape) < 2:
        shape = getattr(arr, "shape", None)
        raise ConfigError(
            source,
            key,
            f"expected a 2-D array of at least 2x2 heights, got shape {shape}",
            "save heights indexed [iy, ix]",
        )
    if not np.issubdtype(arr.dtype, np.number) or np.issubdtype(arr.dtype, np.complexfloating):
        raise ConfigError(
            source, key, f"expected real numbers, got dtype {arr.dtype}", "save floats"
        )
    heights = arr.astype(np.float64)
    if not np.isfinite(heights).all():
        bad = int((~np.isfinite(heights)).sum())
        raise ConfigError(
            source,
            key,
            f"{bad} heights are NaN or infinite",
            "fill the holes (every cell needs a height)",
        )
    if heights.size > _MAX_CELLS:
        raise ConfigError(source, key, f"{heights.size} cells is too many", "downsample the map")
    return heights


def _check_start(terrain: Heightmap, p: VehicleParams, start: StartPose, source: str) -> None:
    off = track_sample_offsets(p.track_length_m, 0.05)
    yaw = math.radians(start.yaw_deg)
    c, s = math.cos(yaw), math.sin(yaw)
    hw = p.track_width_m / 2.0
    xs = np.concatenate([start.x_m + off * c - lat * s for lat in (hw, -hw)])
    ys = np.concatenate([start.y_m + off * s + lat * c for lat in (hw, -hw)])
    if not terrain.contains(xs, ys).all():
        x0, x1, y0, y1 = terrain.extent_m
        raise ConfigError(
            source,
            "start",
            f"the vehicle at ({start.x_m}, {start.y_m}) is not fully on the map "
            f"(x {x0:.2f}..{x1:.2f}, y {y0:.2f}..{y1:.2f})",
            "move the start inside the terrain, or enlarge the map",
        )
