"""The largest possible datagram of each message type, built from the wire specs.

msgpack encodes an unsigned int in more bytes as it grows, a float32 always in 5, and our bins and
blobs at a fixed size, so the message with every field at its largest value (and 8 terrain
samples) is the largest datagram of its type. Tests and ``bench/protocol_bench.py`` check it
against the 200-byte cap.
"""

from __future__ import annotations

from typing import Any

from protocol import codec
from protocol.messages import (
    ANGLE_LIMIT_RAD,
    DISTANCE_LIMIT_M,
    MESSAGE_CLASSES,
    MESSAGE_TYPES,
    Kind,
    Message,
    WireSpec,
)
from vehicle.prediction import (
    MAX_SAMPLES,
    SampleFlag,
    TerrainPrediction,
    TerrainSample,
    TerrainStatus,
)


def _largest_value(spec: WireSpec) -> Any:
    kind = spec.kind
    if kind in (Kind.UINT, Kind.F32, Kind.TIME_US):
        return spec.hi
    cls: Any = spec.cls
    if kind is Kind.FLAGS:
        return cls(codec.flag_mask(cls))
    if kind is Kind.ENUM:
        return max(cls)
    if kind is Kind.BLOB:
        return b"\xff" * spec.size
    if kind is Kind.NESTED:
        return largest_message(cls)
    sample = TerrainSample(
        -DISTANCE_LIMIT_M,
        -ANGLE_LIMIT_RAD,
        ANGLE_LIMIT_RAD,
        SampleFlag(codec.flag_mask(SampleFlag)),
    )
    return TerrainPrediction(
        status=max(TerrainStatus),
        samples=(sample,) * MAX_SAMPLES,
        unknown_distance_m=DISTANCE_LIMIT_M,
        sensed_distance_m=DISTANCE_LIMIT_M,
        known_behind_m=DISTANCE_LIMIT_M,
    )


def largest_message(cls: type[Any]) -> Any:
    """The instance of a wire dataclass whose encoding is longest (every field at its maximum)."""
    return cls(*[_largest_value(spec) for _name, spec in codec.wire_fields(cls)])


def largest_datagram(cls: type[Any]) -> bytes:
    """Its complete authenticated datagram, with the largest session id and counter."""
    msg: Message = largest_message(cls)
    session = 0 if MESSAGE_TYPES[cls].is_handshake else 2**32 - 1
    counter = 0 if session == 0 else 2**64 - 1
    return codec.encode_datagram(msg, session, counter, b"\x00" * 32)


def max_sizes() -> dict[str, int]:
    """Largest authenticated datagram size, in bytes, of every message type."""
    return {cls.__name__: len(largest_datagram(cls)) for cls in MESSAGE_CLASSES.values()}
