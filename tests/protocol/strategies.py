"""Hypothesis strategies for every wire message, derived from the same WireSpecs as the codec."""

from __future__ import annotations

import math
from typing import Any

from hypothesis import strategies as st

from protocol import codec
from protocol.messages import ANGLE_LIMIT_RAD, DISTANCE_LIMIT_M, MESSAGE_CLASSES, Kind, WireSpec
from vehicle.prediction import (
    MAX_SAMPLES,
    SampleFlag,
    TerrainPrediction,
    TerrainSample,
    TerrainStatus,
)


def _floats(lo: float, hi: float) -> st.SearchStrategy[float]:
    return st.floats(min_value=lo, max_value=hi, allow_nan=False, allow_infinity=False)


def _for_spec(spec: WireSpec) -> st.SearchStrategy[Any]:
    cls: Any = spec.cls
    if spec.kind is Kind.UINT:
        return st.integers(int(spec.lo), int(spec.hi))
    if spec.kind is Kind.F32 or spec.kind is Kind.TIME_US:
        return _floats(spec.lo, spec.hi)
    if spec.kind is Kind.FLAGS:
        return st.integers(0, codec.flag_mask(cls)).map(lambda v: cls(v & codec.flag_mask(cls)))
    if spec.kind is Kind.ENUM:
        return st.sampled_from(list(cls))
    if spec.kind is Kind.BLOB:
        return st.binary(min_size=spec.size, max_size=spec.size)
    if spec.kind is Kind.NESTED:
        return message_strategy(cls)
    return terrain_strategy()


def terrain_strategy() -> st.SearchStrategy[TerrainPrediction]:
    angle = _floats(-ANGLE_LIMIT_RAD, ANGLE_LIMIT_RAD)
    sample = st.builds(
        TerrainSample,
        _floats(-DISTANCE_LIMIT_M, DISTANCE_LIMIT_M),
        angle,
        angle,
        st.integers(0, codec.flag_mask(SampleFlag)).map(SampleFlag),
    )
    dist = _floats(0.0, DISTANCE_LIMIT_M)
    return st.builds(
        TerrainPrediction,
        st.sampled_from(list(TerrainStatus)),
        st.lists(sample, max_size=MAX_SAMPLES).map(tuple),
        dist,
        dist,
        dist,
    )


def message_strategy(cls: type[Any]) -> st.SearchStrategy[Any]:
    return st.builds(cls, *[_for_spec(spec) for _n, spec in codec.wire_fields(cls)])


any_message = st.sampled_from(list(MESSAGE_CLASSES.values())).flatmap(message_strategy)


def assert_close(original: Any, decoded: Any, path: str = "") -> None:
    """Decoded equals original up to the wire's quantisation (float32, 1 us, 1 mm, pi/32767)."""
    assert type(original) is type(decoded), path
    if isinstance(original, TerrainPrediction):
        assert original.status == decoded.status, path
        assert len(original.samples) == len(decoded.samples), path
        for a, b in zip(original.samples, decoded.samples, strict=True):
            assert abs(a.distance_m - b.distance_m) <= codec.DISTANCE_LSB_M / 2 + 1e-12, path
            assert abs(a.roll_rad - b.roll_rad) <= codec.ANGLE_LSB_RAD / 2 + 1e-12, path
            assert abs(a.pitch_rad - b.pitch_rad) <= codec.ANGLE_LSB_RAD / 2 + 1e-12, path
            assert a.flags == b.flags, path
        for name in ("unknown_distance_m", "sensed_distance_m", "known_behind_m"):
            assert math.isclose(
                getattr(original, name), getattr(decoded, name), rel_tol=2**-23, abs_tol=1e-37
            ), path
        return
    for name, spec in codec.wire_fields(type(original)):
        a, b = getattr(original, name), getattr(decoded, name)
        where = f"{path}.{name}"
        if spec.kind is Kind.F32:
            assert math.isclose(a, b, rel_tol=2**-23, abs_tol=1e-37), where
        elif spec.kind is Kind.TIME_US:
            assert abs(a - b) <= 0.5e-6 + abs(a) * 1e-15, where
        elif spec.kind in (Kind.NESTED, Kind.TERRAIN):
            assert_close(a, b, where)
        else:
            assert a == b, where
